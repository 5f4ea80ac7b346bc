import pytest

import recast_policy.grounding as grounding
from recast_policy.grounding import (
    DepthEstimator,
    Detector,
    Segmenter,
    SimDepthEstimator,
    SimDetector,
    SimSegmenter,
    make_depth_estimator,
    make_detector,
    make_segmenter,
)


def test_sim_backends_by_name_with_config():
    seg = make_segmenter("sim", edge_sigma_px=1.5)
    det = make_detector("SIM", min_pixels=10)
    dep = make_depth_estimator("sim")
    assert isinstance(seg, SimSegmenter) and seg.edge_sigma_px == 1.5
    assert isinstance(det, SimDetector) and det.min_pixels == 10
    assert isinstance(dep, SimDepthEstimator)
    assert isinstance(seg, Segmenter) and isinstance(det, Detector) and isinstance(dep, DepthEstimator)
    assert not isinstance(seg, Detector)


def test_unknown_names_list_the_valid_ones():
    with pytest.raises(ValueError, match="sim, clipseg"):
        make_segmenter("sam")
    with pytest.raises(ValueError, match="sim, owlv2"):
        make_detector("detr")
    with pytest.raises(ValueError, match="sim, depth_anything"):
        make_depth_estimator("midas")
    with pytest.raises(TypeError, match="string"):
        make_detector(None)
    with pytest.raises(TypeError):
        make_segmenter("sim", no_such_option=1)


@pytest.mark.parametrize("name", ["yolo_world", "YOLO-World", "yoloworld"])
def test_yolo_world_explains_the_optional_extra(name):
    with pytest.raises(ImportError, match=r"optional extra.*opencv-python-headless.*owlv2"):
        make_detector(name)


def test_import_is_light():
    # transformers is imported only when a real backend is built.
    import subprocess
    import sys

    code = "import sys, recast_policy.grounding; print('transformers' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
    assert set(grounding.__all__) <= set(dir(grounding))
