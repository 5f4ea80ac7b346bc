"""RECAST: recasting vision-language semantics into an Actionable Cost map for navigation."""

import logging

from recast_policy.acmap import ACMapConfig

logging.getLogger(__name__).addHandler(logging.NullHandler())

__version__ = "0.1.0"
__all__ = ["ACMapConfig", "__version__"]
