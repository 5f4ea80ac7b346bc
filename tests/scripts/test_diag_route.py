import json
import sys
from pathlib import Path

from floors import open_floor
from hypothesis import given
from hypothesis import strategies as st

from envs.layout import Body
from envs.protocol import EpisodeSpec

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))

import diag_route as MOD  # noqa: E402


@given(st.lists(st.booleans(), max_size=60), st.sampled_from([0.1, 0.5]))
def test_stretches_count_time_without_a_route(flags, dt):
    total, longest, count = MOD.stretches(flags, dt)
    assert total == sum(flags) * dt and 0 <= longest <= total
    assert count == sum(1 for i, f in enumerate(flags) if f and (i == 0 or not flags[i - 1]))
    assert (count == 0) == (longest == 0)


def test_stretches_of_a_known_sequence():
    assert MOD.stretches([False, True, True, False, True], 0.5) == (1.5, 1.0, 2)


def test_summary_counts_long_outages_and_what_opened_them():
    recs = [
        {"success": False, "longest_s": 6.0, "outages": 1, "instruction": "yield",
         "probes": [{"t": 3.0, "semantic": True, "near_robot": False}]},
        {"success": True, "longest_s": 1.0, "outages": 2, "instruction": None, "probes": []},
        {"success": True, "longest_s": 0.0, "outages": 0, "instruction": None, "probes": []},
    ]  # fmt: skip
    s = MOD.summarize(recs)
    assert s["episodes"] == 3 and s["with_outage"] == 2 and s["with_outage_ge_5s"] == 1
    assert s["long_outage_failed"] == 1 and s["failed"] == 1
    assert s["long_outage_by_instruction"] == {"yield": 1}
    assert s["probes"] == 1 and s["probe_opened_by_semantic"] == 1 and s["probe_opened_by_near_robot"] == 0


def test_a_robot_walled_in_on_every_side_is_an_outage_no_relaxation_opens():
    # The robot starts in a closed box of walls: once its search turn has shown it the box
    # there is no route; the walls are depth obstacles, so the semantic probe opens none.
    # (The `near_robot` probe may: it frees NEAR = 1.2 m round the robot, beyond the band of
    # a wall's seen face and its inflation, into the unseen ground behind; until session 20
    # the route memory also recorded ground cells it had no map value for as blocked, which
    # walled that ground off by accident.)
    walls = (
        Body("wall", 1.6, 0.0, size=(0.2, 3.4, 1.5)),
        Body("wall", -1.6, 0.0, size=(0.2, 3.4, 1.5)),
        Body("wall", 0.0, 1.6, size=(3.4, 0.2, 1.5)),
        Body("wall", 0.0, -1.6, size=(3.4, 0.2, 1.5)),
    )
    layout = open_floor(bodies=walls)
    rec = MOD.outages_of(EpisodeSpec("test", 0, "office", 0, 0, None), layout=layout, max_seconds=20.0)
    assert rec["outages"] >= 1 and rec["no_route_s"] >= MOD.PROBE_AFTER and not rec["success"]
    assert rec["probes"] and not any(p["semantic"] for p in rec["probes"])
    assert rec["longest_s"] <= rec["no_route_s"] <= 20.0
    json.dumps(rec)  # plain data
