"""The transformers backends on tiny random models built from configs (no download)."""

import numpy as np
import pytest
import torch

from recast_policy.acmap.config import CameraConfig
from recast_policy.grounding import make_depth_estimator, make_detector, make_segmenter
from recast_policy.grounding.clipseg import ClipSegSegmenter
from recast_policy.grounding.depth_anything import DepthAnythingEstimator
from recast_policy.grounding.owlv2 import Owlv2Detector
from recast_policy.perception import Frame

H, W = 48, 64
CAM = CameraConfig(width=W, height=H)


def frame(seed: int = 0, depth: float = 3.0, black: bool = False) -> Frame:
    rng = np.random.default_rng(seed)
    rgb = np.zeros((H, W, 3), np.uint8) if black else rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
    return Frame(rgb, np.full((H, W), depth, np.float32), np.zeros(3), np.zeros(2))


@pytest.fixture(scope="module")
def clipseg(tiny_models):
    return ClipSegSegmenter(tiny_models["clipseg"], device="cpu")


@pytest.fixture(scope="module")
def owlv2(tiny_models):
    return Owlv2Detector(tiny_models["owlv2"], device="cpu", score_threshold=0.0, camera=CAM)


@pytest.fixture(scope="module")
def depth_anything(tiny_models):
    return DepthAnythingEstimator(tiny_models["depth_anything"], device="cpu")


def test_clipseg_maps_shape_range_and_label_bookkeeping(clipseg):
    f = frame()
    labels = ["person", "floor", "chair"]
    p = clipseg.segment(f, labels)
    assert p.shape == (3, H, W) and p.dtype == np.float32
    assert p.min() >= 0 and p.max() <= 1 and p.std(axis=(1, 2)).min() > 0
    assert not np.allclose(p[0], p[1])  # different texts condition different maps
    # Each map depends on its own label only: order and batching change nothing.
    np.testing.assert_allclose(clipseg.segment(f, labels[::-1]), p[::-1], atol=1e-5)
    np.testing.assert_allclose(clipseg.segment(f, ["floor"])[0], p[1], atol=1e-5)
    clipseg.batch_size = 2
    try:
        np.testing.assert_allclose(clipseg.segment(f, labels), p, atol=1e-5)
    finally:
        clipseg.batch_size = 8
    assert clipseg.segment(f, []).shape == (0, H, W)
    black = clipseg.segment(frame(black=True), labels)
    assert black.shape == (3, H, W) and np.isfinite(black).all()


def test_owlv2_boxes_scores_and_ground_points(owlv2):
    f = frame()
    dets = owlv2.detect(f, ["person", "chair"])
    assert dets and [d.index for d in dets] == list(range(len(dets)))
    for d in dets:
        u0, v0, u1, v1 = d.box
        assert 0 <= u0 < u1 <= W and 0 <= v0 < v1 <= H
        assert 0 <= d.score <= 1 and d.label in ("person", "chair")
        assert d.ground_xy is not None and d.ground_xy[0] > 0
    # Per-label NMS leaves no same-label pair overlapping beyond the IoU threshold.
    from torchvision.ops import box_iou

    for lab in ("person", "chair"):
        b = torch.tensor([d.box for d in dets if d.label == lab]).reshape(-1, 4)
        iou = box_iou(b, b) - torch.eye(len(b))
        assert iou.numel() == 0 or iou.max() <= owlv2.nms_iou + 1e-6
    # NaN depth: detections survive without ground points.
    nan = owlv2.detect(frame(depth=np.nan), ["person"])
    assert nan and all(d.ground_xy is None for d in nan)
    assert owlv2.detect(f, []) == []


def test_owlv2_threshold_cap_and_black_frame(tiny_models):
    strict = Owlv2Detector(tiny_models["owlv2"], device="cpu", score_threshold=0.999, camera=CAM)
    assert strict.detect(frame(), ["person"]) == []
    capped = Owlv2Detector(
        tiny_models["owlv2"], device="cpu", score_threshold=0.0, max_detections=2, camera=CAM
    )
    dets = capped.detect(frame(black=True), ["person", "chair"])
    assert len(dets) <= 2 and all(np.isfinite(d.box).all() for d in dets)
    with pytest.raises(ValueError, match="score_threshold"):
        Owlv2Detector(tiny_models["owlv2"], device="cpu", score_threshold=1.0)


def test_depth_anything_metric_output(depth_anything, tiny_models):
    d = depth_anything.depth(frame())
    assert d.shape == (H, W) and d.dtype == np.float32
    assert np.isfinite(d).all() and d.min() >= 0 and d.max() <= depth_anything.max_depth == 20
    assert d.std() > 0
    assert np.isfinite(depth_anything.depth(frame(black=True))).all()
    scaled = DepthAnythingEstimator(tiny_models["depth_anything"], device="cpu", scale=0.5)
    np.testing.assert_allclose(scaled.depth(frame()), 0.5 * d, rtol=1e-5, atol=1e-5)
    with pytest.raises(ValueError, match="relative"):
        DepthAnythingEstimator(tiny_models["depth_anything_relative"], device="cpu")


def test_save_and_reload_from_a_local_folder(tmp_path, clipseg, owlv2, depth_anything):
    f = frame(3)
    clipseg.save_pretrained(tmp_path / "c")
    np.testing.assert_allclose(
        ClipSegSegmenter(tmp_path / "c", device="cpu").segment(f, ["person"]),
        clipseg.segment(f, ["person"]),
        atol=1e-6,
    )
    owlv2.save_pretrained(tmp_path / "o")
    again = Owlv2Detector(str(tmp_path / "o"), device="cpu", score_threshold=0.0, camera=CAM)
    assert again.detect(f, ["chair"]) == owlv2.detect(f, ["chair"])
    depth_anything.save_pretrained(tmp_path / "d")
    np.testing.assert_allclose(
        DepthAnythingEstimator(tmp_path / "d", device="cpu").depth(f), depth_anything.depth(f), atol=1e-6
    )


def test_factories_build_the_real_backends(tiny_models):
    assert isinstance(make_segmenter("clipseg", model=tiny_models["clipseg"], device="cpu"), ClipSegSegmenter)
    assert isinstance(make_detector("OWLv2", model=tiny_models["owlv2"], device="cpu"), Owlv2Detector)
    est = make_depth_estimator("depth-anything", model=tiny_models["depth_anything"], device="cpu")
    assert isinstance(est, DepthAnythingEstimator)


def test_missing_models_fail_clearly(tmp_path, monkeypatch):
    missing = tmp_path / "no_such_model"
    for cls in (ClipSegSegmenter, Owlv2Detector, DepthAnythingEstimator):
        with pytest.raises(FileNotFoundError, match="does not exist"):
            cls(missing, device="cpu")
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="no loadable"):
        ClipSegSegmenter(tmp_path / "empty", device="cpu")
    (tmp_path / "file.bin").write_bytes(b"x")
    with pytest.raises(FileNotFoundError, match="is a file"):
        Owlv2Detector(tmp_path / "file.bin", device="cpu")
    # Offline: a hub id that is not cached fails at once, naming HF_HUB_OFFLINE.
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    monkeypatch.setenv("HF_HOME", str(tmp_path / "hf_home"))
    with pytest.raises(OSError, match="HF_HUB_OFFLINE"):
        DepthAnythingEstimator("recast-tests/no-such-model", device="cpu")


@pytest.mark.skipif(torch.cuda.is_available(), reason="checks the CPU-only error")
def test_cuda_request_without_cuda_is_an_error(tiny_models):
    with pytest.raises(ValueError, match="CUDA"):
        ClipSegSegmenter(tiny_models["clipseg"], device="cuda")


def test_a_tokenizer_from_a_vocabulary_the_test_writes(tmp_path):
    import json

    from transformers import CLIPTokenizer

    from recast_policy.grounding import tiny

    # Byte-level BPE over letters; merges build "chair" and "floor" into single tokens.
    merges = ["c h", "a i", "ai r</w>", "ch air</w>", "f l", "o o", "oo r</w>", "fl oor</w>"]
    tokens = [*"abcdefghijklmnopqrstuvwxyz", *(c + "</w>" for c in "abcdefghijklmnopqrstuvwxyz")]
    tokens += ["".join(m.split()) for m in merges] + ["<|startoftext|>", "<|endoftext|>"]
    vocab = {t: i for i, t in enumerate(tokens)}
    folder = tmp_path / "vocab"
    folder.mkdir()
    (folder / "vocab.json").write_text(json.dumps(vocab))
    (folder / "merges.txt").write_text("#version: 0.2\n" + "\n".join(merges) + "\n")
    tok = CLIPTokenizer.from_pretrained(folder, model_max_length=16)
    ids = tok("chair")["input_ids"]
    assert ids == [vocab["<|startoftext|>"], vocab["chair</w>"], vocab["<|endoftext|>"]]
    assert tok("floor")["input_ids"][1] == vocab["floor</w>"]
    seg = ClipSegSegmenter(tiny.build_clipseg(tmp_path, tokenizer=tok), device="cpu")
    assert seg.processor.tokenizer.get_vocab() == tok.get_vocab()
    p = seg.segment(frame(), ["chair", "floor", "a very long label that the tokenizer must truncate to fit"])
    assert p.shape == (3, H, W) and p.min() >= 0 and p.max() <= 1


class FakeModel:
    """Stands in for a transformers model: returns fixed outputs whatever the inputs."""

    def __init__(self, **outputs):
        self.outputs = outputs
        self.calls = []

    def __call__(self, **inputs):
        from types import SimpleNamespace

        self.calls.append({k: tuple(v.shape) for k, v in inputs.items()})
        return SimpleNamespace(**{k: v.clone() for k, v in self.outputs.items()})


def test_clipseg_resizes_logits_to_the_frame_and_applies_a_sigmoid(tiny_models):
    seg = ClipSegSegmenter(tiny_models["clipseg"], device="cpu")
    logits = torch.full((2, 32, 32), -20.0)
    logits[0, :, :16] = 20.0  # label 0: left half; label 1: nothing
    seg.model = FakeModel(logits=logits)
    p = seg.segment(frame(), ["person", "floor"])
    assert seg.model.calls[0]["pixel_values"][0] == 2  # one image row per label
    assert (p[0, :, : W // 2 - 2] > 0.99).all() and (p[0, :, W // 2 + 2 :] < 0.01).all()
    assert (p[1] < 0.01).all()


def test_owlv2_boxes_are_scaled_from_the_padded_square(tiny_models):
    det = Owlv2Detector(tiny_models["owlv2"], device="cpu", score_threshold=0.5, camera=CAM)
    # Normalised (cx, cy, w, h) relative to the bottom/right-padded 64x64 square.
    boxes = torch.tensor([[[0.25, 0.25, 0.1, 0.2], [0.5, 0.7, 0.2, 0.2], [0.26, 0.25, 0.1, 0.2]]])
    logits = torch.tensor([[[5.0, -5.0], [-5.0, 3.0], [4.0, -5.0]]])
    det.model = FakeModel(logits=logits, pred_boxes=boxes)
    dets = det.detect(frame(), ["person", "chair"])
    # The third box duplicates the first (IoU > 0.3, same label, lower score): suppressed.
    assert [d.label for d in dets] == ["person", "chair"]
    np.testing.assert_allclose(dets[0].box, (12.8, 9.6, 19.2, 22.4), atol=1e-4)
    np.testing.assert_allclose(dets[1].box, (25.6, 38.4, 38.4, 48.0), atol=1e-4)  # clipped at H = 48
    assert dets[0].score == pytest.approx(torch.sigmoid(torch.tensor(5.0)).item())


def test_depth_anything_resizes_the_prediction(tiny_models):
    est = DepthAnythingEstimator(tiny_models["depth_anything"], device="cpu")
    pred = torch.linspace(1.0, 30.0, 28)[:, None].expand(28, 42)[None].contiguous()  # grows downwards
    est.model = FakeModel(predicted_depth=pred)
    d = est.depth(frame())
    assert d.shape == (H, W)
    assert (np.diff(d[:, 10]) >= -1e-5).all() and d[0, 0] < 2.0 and d.max() == pytest.approx(20.0)
