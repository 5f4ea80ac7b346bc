import dataclasses
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))

import diag_collision_roles as dcr  # noqa: E402

from envs.protocol import episode_layout, suite_episodes  # noqa: E402


def _yield_spec():
    return next(s for s in suite_episodes("dynanav85") if s.instruction == "yield")


def _record(spec, collisions):
    # the fields the script reads: the episode's key and what regenerates its layout
    return {**dataclasses.asdict(spec), "collisions": collisions, "collision": bool(collisions)}


def test_generated_layouts_name_a_role_for_every_pedestrian_and_keep_the_frozen_digest():
    from envs.protocol import FROZEN, check_frozen

    spec = _yield_spec()
    layout = episode_layout(spec)
    roles = layout.meta["pedestrian_roles"]
    assert len(roles) == len(layout.pedestrians) and set(roles) <= set(dcr.ROLES)
    # a yield brings two crossers and one person walking the route the other way
    assert roles.count("crosser") >= 2 and roles[0] == "oncoming"
    assert check_frozen("dynanav85") == FROZEN["dynanav85"]  # meta stays out of the digest


def test_collisions_are_filed_by_role_and_a_change_by_its_first_collision(tmp_path):
    spec = _yield_spec()
    roles = episode_layout(spec).meta["pedestrian_roles"]
    crosser, oncoming = roles.index("crosser"), roles.index("oncoming")
    hit = lambda t, i: {"t": t, "where": [0.0, 0.0], "kind": "person", "person": i}  # noqa: E731
    run = tmp_path / "run.jsonl"
    run.write_text(json.dumps(_record(spec, [hit(9.0, oncoming), hit(4.0, crosser)])) + "\n")
    ref = tmp_path / "ref.jsonl"
    ref.write_text(json.dumps(_record(spec, [{"t": 2.0, "where": [0, 0], "kind": "contact"}])) + "\n")
    out = dcr.main([str(run), "--against", str(ref), "--out", str(tmp_path / "r.json")])
    t = out[str(run)]
    assert t["collisions"]["crosser"] == 1 and t["collisions"]["oncoming"] == 1
    assert t["first_collisions"] == {"crosser": 1, "oncoming": 0, "wanderer": 0}  # the earlier one
    assert t["people"]["crosser"] == roles.count("crosser")
    ignoring = [r for r, p in zip(roles, episode_layout(spec).pedestrians, strict=True) if p.ignores_robot]
    assert t["people_ignoring"]["crosser"] == ignoring.count("crosser")
    assert t["against_reference"]["only_run"]["by_role"]["crosser"] == 1
    assert out[str(ref)]["episodes_with_a_person_collision"] == 0  # a contact is no person
    assert (
        json.loads((tmp_path / "r.json").read_text())[str(run)]["first_collision_median_t"]["crosser"] == 4.0
    )


def test_records_without_the_person_index_are_refused(tmp_path):
    spec = _yield_spec()
    old = tmp_path / "old.jsonl"
    old.write_text(json.dumps(_record(spec, [{"t": 1.0, "where": [0, 0], "kind": "person"}])) + "\n")
    with pytest.raises(ValueError, match="names no `person`"):
        dcr.main([str(old)])
