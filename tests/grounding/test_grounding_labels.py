import pytest

from recast_policy.grounding.labels import (
    CONSERVATIVE_SCORES,
    SAFETY_VOCABULARY,
    check_labels,
    conservative_score,
    normalize_label,
    redetection_labels,
)


@pytest.mark.parametrize(
    ("text", "canon"),
    [
        ("Person", "person"),
        ("  PEOPLE ", "person"),
        ("persons", "person"),
        ("pedestrians", "person"),
        ("a chair", "chair"),
        ("the Benches", "bench"),
        ("boxes", "box"),
        ("puddles", "puddle"),
        ("shelves", "shelf"),
        ("construction_fences", "construction fence"),
        ("traffic-cones", "traffic cone"),
        ("cones", "traffic cone"),
        ("trash cans", "bin"),
        ("grass", "grass"),
        ("glass", "glass"),
        ("wet   floor", "wet floor"),
        ("bus", "bus"),
        ("", ""),
        ("   ", ""),
    ],
)
def test_normalize_label(text, canon):
    assert normalize_label(text) == canon


def test_normalisation_never_merges_distinct_classes():
    assert normalize_label("bed") != normalize_label("flower bed")
    assert normalize_label("wall") != normalize_label("cubicle wall")
    assert normalize_label("table") != normalize_label("meeting table")


def test_check_labels_rejects_bad_input_by_name():
    assert check_labels(("a", "b")) == ["a", "b"]
    assert check_labels([]) == []
    with pytest.raises(TypeError, match="single string"):
        check_labels("person")
    with pytest.raises(TypeError, match=r"labels\[1\]"):
        check_labels(["person", 3])
    with pytest.raises(ValueError, match=r"surfaces\[0\] is empty"):
        check_labels([" "], "surfaces")


def test_redetection_labels_adds_safety_vocabulary_once():
    assert "person" in SAFETY_VOCABULARY
    assert redetection_labels(["chair", "desk", "Chairs"]) == ["chair", "desk", "person"]
    assert redetection_labels(["people", "desk"]) == ["people", "desk"]
    assert redetection_labels([]) == list(SAFETY_VOCABULARY)


def test_conservative_score_person_is_zero():
    assert CONSERVATIVE_SCORES["person"] == 0.0
    assert conservative_score("Pedestrian") == 0.0
    assert conservative_score("chair", default=0.3) == 0.3
    assert conservative_score("chairs", {"chair": 0.7}) == 0.7
