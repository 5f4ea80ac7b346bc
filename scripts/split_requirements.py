"""The project's requirements, split for the install (`scripts/install_venv.sh`).

Writes every requirement of `pyproject.toml` (its dependencies and the `dev` extra) but
pybullet's to OUT, one per line, and prints pybullet's own pin (`pybullet==X`), which the
install builds from source in the background while pip installs the rest.

    python scripts/split_requirements.py OUT [--pyproject pyproject.toml]
"""

from __future__ import annotations

import argparse
import sys
import tomllib
from pathlib import Path


def split_requirements(pyproject: dict) -> tuple[list[str], str]:
    """(the requirements but pybullet's, pybullet's pin) of a parsed pyproject.toml.

    Raises:
        ValueError: the project does not pin pybullet exactly once with `==`.
    """
    project = pyproject.get("project", {})
    reqs = list(project.get("dependencies", [])) + list(
        project.get("optional-dependencies", {}).get("dev", [])
    )
    named = [r for r in reqs if r.replace(" ", "").lower().startswith("pybullet")]
    pinned = [r for r in named if r.replace(" ", "").lower().startswith("pybullet==")]
    if len(named) != 1 or len(pinned) != 1:
        raise ValueError(f"pyproject.toml must pin pybullet exactly once (pybullet==X), found {named}")
    return [r for r in reqs if r not in named], pinned[0].replace(" ", "")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("out", help="file to write the requirements but pybullet's to")
    p.add_argument("--pyproject", default="pyproject.toml")
    args = p.parse_args(argv)
    try:
        rest, pybullet = split_requirements(tomllib.loads(Path(args.pyproject).read_text()))
    except ValueError as e:
        print(f"split_requirements: {e}", file=sys.stderr)
        return 1
    Path(args.out).write_text("\n".join(rest) + "\n")
    print(pybullet)
    return 0


if __name__ == "__main__":
    sys.exit(main())
