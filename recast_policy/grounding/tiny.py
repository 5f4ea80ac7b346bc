"""Tiny randomly initialised CLIPSeg, OWLv2 and Depth Anything model folders.

For tests and latency benchmarks of the transformers backends where no weights can be
downloaded (DESIGN.md "What cannot run here"): each is built from a config (a few thousand
parameters), with a CLIP tokenizer built from a vocabulary written here, and saved with its
processor by `save_pretrained`, so the backends load it exactly as they load a real checkpoint.
The weights are drawn from N(0, 0.3^2) so outputs vary across pixels and labels (the default
initialisation leaves some heads at exactly zero). Their outputs mean nothing.
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import torch

if TYPE_CHECKING:
    from transformers import CLIPTokenizer

__all__ = ["build_clipseg", "build_depth_anything", "build_owlv2", "build_tokenizer", "write_vocab"]

logger = logging.getLogger(__name__)

LETTERS = "abcdefghijklmnopqrstuvwxyz"
MERGES = ["p e", "pe r", "s o", "o n</w>", "c h", "a i", "i r</w>"]
TEXT_LEN = 16
IMAGE = 32


def write_vocab(folder: str | os.PathLike) -> Path:
    """vocab.json + merges.txt of a byte-level BPE over lower-case letters, CLIP's special
    tokens last (OWLv2 masks a query whose first id is 0, so <|startoftext|> must not be 0)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    vocab: dict[str, int] = {}
    for c in LETTERS:
        vocab[c] = len(vocab)
        vocab[c + "</w>"] = len(vocab)
    for m in MERGES:
        a, b = m.split()
        vocab.setdefault(a + b, len(vocab))
    vocab["<|startoftext|>"] = len(vocab)
    vocab["<|endoftext|>"] = len(vocab)
    (folder / "vocab.json").write_text(json.dumps(vocab))
    (folder / "merges.txt").write_text("#version: 0.2\n" + "\n".join(MERGES) + "\n")
    return folder


def build_tokenizer(folder: str | os.PathLike) -> CLIPTokenizer:
    """A CLIP tokenizer over `write_vocab`'s vocabulary (written to `folder`), 16 tokens long
    at most."""
    from transformers import CLIPTokenizer

    return CLIPTokenizer.from_pretrained(write_vocab(folder), model_max_length=TEXT_LEN)


def _randomise(model: torch.nn.Module, seed: int) -> None:
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for p in model.parameters():
            p.copy_(torch.randn(p.shape, generator=g) * 0.3)


def _text_config(tok: CLIPTokenizer) -> dict[str, Any]:
    return dict(
        vocab_size=len(tok),
        hidden_size=16,
        intermediate_size=32,
        num_hidden_layers=2,
        num_attention_heads=2,
        max_position_embeddings=TEXT_LEN,
        bos_token_id=tok.bos_token_id,
        eos_token_id=tok.eos_token_id,
        pad_token_id=tok.pad_token_id,
    )


def build_clipseg(folder: str | os.PathLike, seed: int = 0, tokenizer: CLIPTokenizer | None = None) -> Path:
    """Save a tiny CLIPSeg (32x32 input) with its processor to `folder/clipseg`; return the path.

    `tokenizer` (default `build_tokenizer`) must have CLIP's special tokens, none with id 0.
    """
    from transformers import CLIPSegConfig, CLIPSegForImageSegmentation, CLIPSegProcessor, ViTImageProcessor

    folder = Path(folder)
    tok = tokenizer if tokenizer is not None else build_tokenizer(folder / "vocab")
    vision = dict(
        hidden_size=16,
        intermediate_size=32,
        num_hidden_layers=3,
        num_attention_heads=2,
        image_size=IMAGE,
        patch_size=8,
    )
    cfg = CLIPSegConfig(
        text_config=_text_config(tok),
        vision_config=vision,
        projection_dim=16,
        extract_layers=[1, 2],
        reduce_dim=8,
        decoder_num_attention_heads=2,
        decoder_intermediate_size=16,
    )
    model = CLIPSegForImageSegmentation(cfg).eval()
    _randomise(model, seed)
    out = folder / "clipseg"
    model.save_pretrained(out)
    proc = CLIPSegProcessor(
        image_processor=ViTImageProcessor(size={"height": IMAGE, "width": IMAGE}), tokenizer=tok
    )
    proc.save_pretrained(out)
    logger.debug("tiny CLIPSeg written to %s", out)
    return out


def build_owlv2(folder: str | os.PathLike, seed: int = 0, tokenizer: CLIPTokenizer | None = None) -> Path:
    """Save a tiny OWLv2 (32x32 input, 16 patches) with its processor to `folder/owlv2`."""
    from transformers import Owlv2Config, Owlv2ForObjectDetection, Owlv2ImageProcessor, Owlv2Processor

    folder = Path(folder)
    tok = tokenizer if tokenizer is not None else build_tokenizer(folder / "vocab")
    vision = dict(
        hidden_size=16,
        intermediate_size=32,
        num_hidden_layers=2,
        num_attention_heads=2,
        image_size=IMAGE,
        patch_size=8,
    )
    cfg = Owlv2Config(text_config=_text_config(tok), vision_config=vision, projection_dim=16)
    model = Owlv2ForObjectDetection(cfg).eval()
    _randomise(model, seed)
    out = folder / "owlv2"
    model.save_pretrained(out)
    proc = Owlv2Processor(
        image_processor=Owlv2ImageProcessor(size={"height": IMAGE, "width": IMAGE}), tokenizer=tok
    )
    proc.save_pretrained(out)
    return out


def build_depth_anything(
    folder: str | os.PathLike, seed: int = 0, kind: str = "metric", max_depth: int = 20
) -> Path:
    """Save a tiny Depth Anything (Dinov2 backbone, 28 px input) with its DPT image processor to
    `folder/depth_anything_<kind>`; `kind` is "metric" or "relative", `max_depth` in metres."""
    from transformers import (
        DepthAnythingConfig,
        DepthAnythingForDepthEstimation,
        Dinov2Config,
        DPTImageProcessor,
    )

    backbone = Dinov2Config(
        image_size=28,
        patch_size=14,
        hidden_size=16,
        num_hidden_layers=2,
        num_attention_heads=2,
        intermediate_size=32,
        out_indices=[1, 2],
        reshape_hidden_states=False,
    )
    cfg = DepthAnythingConfig(
        backbone_config=backbone,
        patch_size=14,
        reassemble_hidden_size=16,
        reassemble_factors=[2, 1],
        neck_hidden_sizes=[8, 16],
        fusion_hidden_size=8,
        head_hidden_size=4,
        depth_estimation_type=kind,
        max_depth=max_depth,
    )
    model = DepthAnythingForDepthEstimation(cfg).eval()
    _randomise(model, seed)
    out = Path(folder) / f"depth_anything_{kind}"
    model.save_pretrained(out)
    DPTImageProcessor(
        size={"height": 28, "width": 28}, keep_aspect_ratio=True, ensure_multiple_of=14
    ).save_pretrained(out)
    return out
