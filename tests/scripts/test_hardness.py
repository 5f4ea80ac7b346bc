import json

import pytest
from script_module import load_script


def test_a_folder_of_another_method_is_refused_by_name(tmp_path):
    mod = load_script("hardness")
    rec = {"suite": "dynanav85", "offset": 0, "family": "office", "index": 0, "method": "goal"}
    (tmp_path / "episodes.jsonl").write_text(json.dumps(rec) + "\n")
    assert list(mod._records(str(tmp_path), "dynanav85", 0, "goal")) == [("office", 0)]
    assert mod._records(str(tmp_path), "dynanav85", 1, "expert") == {}  # nothing at another offset
    with pytest.raises(SystemExit, match=r"holds records of goal, not expert"):
        mod._records(str(tmp_path), "dynanav85", 0, "expert")
    with pytest.raises(SystemExit, match=r"holds records of suite dynanav85, not dynanav85r1"):
        mod._records(str(tmp_path), "dynanav85r1", 0, "goal")
