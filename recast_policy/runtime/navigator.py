"""The training-free RECAST navigator (Section III-C, last paragraph; Table I "RECAST (MPC)").

One loop, DESIGN.md's data flow, with no trained component::

    frame ─┬─> detector(current, pivot labels + person) ─> matched verdicts ─┐
           │   segmenter(current, pivot surface labels) ─> M^T_cur ──────────┴─> M_score,cur
           └─> judge(frame), one query in flight (JudgeScheduler) ──> pivot
    pivot answer ─> segmenter + verdicts ─> M^T M^C M^H M^P ─> M_score,pv (cached per pivot)
    (M_score,pv carried by odometry, M_score,cur, depth obstacles) ─> MPC cost grid
    MPPI over unicycle rollouts ─> one trajectory, current-map veto ─> controller ─> (v, w)

The navigator decides every Δ = 0.5 s (every 5th env step) and tracks its plan with the
waypoint controller in between. It reads frames only (`recast_policy.perception.Frame`,
built from the whitelisted observation and `info` keys); simulator truth reaches it only
through the simulator judge and grounding backends.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import logging
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import torch

from recast_policy.acmap.bev import bev_cell_centres, rasterize_ground
from recast_policy.acmap.camera import camera_rotation, pixel_centres, pixel_rays
from recast_policy.acmap.config import ACMapConfig, BEVConfig
from recast_policy.acmap.gap import gap_map_bev, object_half_widths
from recast_policy.acmap.maps import FrameMaps, build_frame_maps
from recast_policy.acmap.objects import GapPairs, ObjectSet
from recast_policy.geometry.se2 import se2_relative
from recast_policy.grounding.base import Detector, Segmenter
from recast_policy.grounding.geometry import box_foot_ratio, box_surface_points, camera_for_frame
from recast_policy.grounding.labels import SAFETY_VOCABULARY, normalize_label
from recast_policy.grounding.tracking import redetect, to_object_set
from recast_policy.judge.answer import JudgeAnswer, SurfaceVerdict
from recast_policy.judge.convert import ACMapInputs, to_acmap_inputs
from recast_policy.perception import Detection, Frame
from recast_policy.planning import (
    CostGrid,
    GroundMemory,
    MPCConfig,
    Plan,
    PlanStatus,
    RouteConfig,
    RouteGuide,
    RouteMemory,
    RouteTarget,
    TrainingFreePlanner,
    Watchdog,
    WaypointController,
    build_cost_grid,
    depth_ground,
    depth_obstacles,
    escapable_near,
    lift_depth_strided,
    person_cells,
    person_points,
    select_memory,
    transport_grid,
    with_ground_memory,
    with_margin,
    with_memory,
    with_zones,
)
from recast_policy.planning.guard import GuardConfig, GuardResult, guard_command
from recast_policy.planning.planner import people_ahead
from recast_policy.planning.route import BLOCKED, bev_cells, body_to_world, world_to_body
from recast_policy.runtime.people import (
    PersonTracker,
    TrackerConfig,
    TrafficConfig,
    TrafficMemory,
    person_centres,
)
from recast_policy.runtime.scheduler import JudgeScheduler, Pivot, TickState

__all__ = ["NavigatorConfig", "PivotMaps", "RecastMPCNavigator", "StepRecord", "pool_surface_verdicts"]

log = logging.getLogger(__name__)

UNNAMED_GROUND = ("blocked", "route", "unknown")
"""The values of `NavigatorConfig.unnamed_ground`."""


def pool_surface_verdicts(
    surfaces: Sequence[SurfaceVerdict], history: dict[str, list[float]]
) -> tuple[SurfaceVerdict, ...]:
    """One answer's surface verdicts with each score replaced by the median of every score
    given to its label so far, this answer's included (`NavigatorConfig.pool_surfaces`).

    `history` (label -> scores, labels as `normalize_label` writes them) is updated in place;
    the verdicts keep their order and labels."""
    out = []
    for v in surfaces:
        seen = history.setdefault(normalize_label(v.label), [])
        seen.append(float(v.score))
        out.append(SurfaceVerdict(v.label, float(np.median(seen))))
    return tuple(out)


@dataclass(frozen=True)
class NavigatorConfig:
    """Settings of the training-free navigator."""

    acmap: ACMapConfig = field(default_factory=lambda: ACMapConfig.preset("sim"))
    mpc: MPCConfig = field(default_factory=MPCConfig)
    steps_per_delta: int = 5
    """Env steps per decision (Δ = 0.5 s at 10 Hz)."""
    env_dt: float = 0.1
    """Seconds per env step (frame.step * env_dt is the frame's time)."""
    unmentioned: str = "conservative"
    """What a pivot detection the judge gave no verdict gets: "conservative" (its label
    class's conservative score: person and unknown classes 0) or "ignore" (no hole)."""
    match_gate: float = 1.0
    """Metres: a current detection matches a pivot object of its label within this distance
    of the odometry-carried ground point."""
    person_radius: float = 0.5
    """Minimum hole radius R (m) of a detected person: people move ~0.6 m per Δ, so the
    paper's static R = 0.25 m hole is too tight for a map refreshed every Δ. Measured at the
    paper's 0.25 on the frozen dynanav85 (offset 0, session 9's defaults otherwise): SR / CR /
    compliance 71.8 / 68.2 / 79.7 against 69.4 / 71.8 / 90.6, 143 collisions with people
    against 162; 9 episodes newly broke their instruction (4 forbidden-terrain, 3 keep-away
    grazes, a pass-between and a yield), so it stays 0.5. Measured again at session 24's
    defaults (session 25, `docs/results/dynanav85_epyc*/mpc_person_radius025.*`, offsets 0-2):
    SR 183 of 255 against 184, compliant 172 of 192 against 179 (13 instructions newly broken:
    6 yields, 4 wet floors, a rug, 2 pass-betweens; 6 newly kept), with a collision 186
    against 184."""
    standing_verdicts: bool = True
    """Keep-away verdicts persist by label for the episode (`_apply_standing`, a named addition:
    the paper's current-frame refresh carries only the newest pivot's verdicts)."""
    instruction_keep_away: bool = True
    """Take the keep-away classes the judge states from the instruction (`JudgeAnswer.
    keep_away`, a named addition) as standing verdicts at once, before any pivot frame shows
    such an object: the current-frame refresh then redetects the class, gives every
    detection the distance as its hole radius and remembers its zone (`_remember_zones`).
    Without it an object that first came into view between two answers got its distance one
    judge lag later: on the frozen dynanav85 both keep-away violations (office 3, warehouse
    11) came before any verdict on the object (traced: warehouse 11's forklift verdict
    arrived at t = 7.0 s, the robot had come within 1.19 m of its 1.2 m at 5.8 s).
    The class stands for every object of it, as a verdict does (an instruction naming "the
    fence" among four is read conservatively). Measured with people's pixels kept out of
    surface zones (`_surface_points`), SR / CR / compliance on the frozen dynanav85, offset 0:
    69.4 / 71.8 / 90.6 on, against 70.6 / 69.4 / 89.1 at session 8 (keep-away violations 2
    -> 1, office 3 and warehouse 11 mended, office 24 grazed its printer by 2 cm; outdoor 3,
    four fences of which the instruction means one, lost its success at the timeout);
    held-out offset 1: 68.2 / 63.5 / 82.8 against 65.9 / 64.7 / 81.2 (3 successes won, 1
    lost; keep-away violations 3 -> 2). Needs `standing_verdicts`."""
    instruction_yield: bool = True
    """Take the yield distance the judge states from the instruction (`JudgeAnswer.
    yield_distance`, a named addition) as the episode's yield radius at once, before any pivot
    frame shows a person; the paper's radius rides on a verdict on a seen person, so a first
    answer on a frame without people left the robot unaware of the yield until a later answer
    saw one (traced: warehouse 20 of offset 2, the yield broken at t = 5.5 s with no yield
    radius yet). Needs `standing_verdicts`."""
    survey: bool = False
    """With an instruction, turn once on the spot after the first answer before driving (a
    named addition, off by default): an instruction names things ("pass between the two
    plants", "stay away from the printer") the judge can only ground once a pivot frame shows
    them, and the camera sees 90 degrees. Without it on the frozen dynanav85, 5 of 10
    pass-between episodes never passed between the pair (the two traced had never had both in
    one pivot frame), and a keep-away printer 47 degrees off the first view got its verdict
    only when the robot was already too close (office 3). Measured with every other session-5
    default, SR / CR / compliance, offset 0: on 67.1 / 71.8 / 85.9, off 63.5 / 75.3 / 78.1;
    held-out offset 1: on 51.8 / 72.9 / 76.6, off 63.5 / 64.7 / 79.7. Over the 170 episodes
    the turn costs 4 SR points and 2.4 CR points for 2.4 compliance points (the robot stands
    turning among people for 8 s), so it is off. Skipped when the turn's footprint sweep is
    unsafe; `survey_turn` radians."""
    survey_turn: float = 2.0 * math.pi
    first_wait_turn: bool = True
    """While the judge's first answer is awaited, turn on the spot toward the goal when its
    bearing lies outside the view rule's field (`MPCConfig.fov_margin_deg`), instead of
    standing still (a named addition, session 47). The first answer takes 1-3 s (the lag),
    and the robot then turned to face its route for 1.45 s per episode on dynanav85 offset 0
    while still within 2 m of its start, where 28 of the 61 first collisions with people
    begin (`docs/results/dynanav85_avx512/diag_plan_time_start.*`). The turn has no map yet:
    it stops when the base refuses it (two Delta without motion). Measured on all 850
    episodes of dynanav85 offsets 0-9 (`scripts/eval.py --method=mpc --set
    first_wait_turn=true --seed-offset=S`, `docs/results/dynanav85_avx512*/mpc.*`, against
    the standing wait's `mpc_session45.*`): SR 80.6 against 80.0 (33 won, 28 lost), CR 65.6
    against 66.9 (52 episodes better, 41 worse, McNemar p 0.30; better at 7 offsets of 10),
    compliance 94.1 against 93.6 (94.8 against 95.0 over successful episodes), mean episode
    33.4 s against 34.1 s; episodes with a contact with a static body 36 against 38 (none
    before 4 s; contact onsets 136 against 90, mostly from six episodes wedged on a jamb or a
    desk for tens of seconds long after the start). The default since session 47: no rate is
    worse by more than 0.2 points, though the CR gain is within the churn."""
    first_wait_turn_deg: float | None = None
    """Degrees either side of the heading within which the `first_wait_turn` turn leaves the
    goal; None: the view rule's field (`MPCConfig.fov_margin_deg`, 75 degrees). A turn lasts
    at least one Delta (0.4 rad at `MPCConfig.rotate_speed`), so a field narrower than about 12
    degrees can swing the goal from one side to the other. At 20 on dynanav85 offsets 0-2
    (session 47, `scripts/eval.py --method=mpc --set first_wait_turn_deg=20`,
    `docs/results/dynanav85_avx512*/mpc_first_wait_turn20.*`), SR / CR / compliance 81.2 /
    67.1 / 96.9, 84.7 / 60.0 / 93.8 and 77.6 / 63.5 / 98.4, against the default's 81.2 / 69.4
    / 92.2, 85.9 / 64.7 / 95.3 and 80.0 / 65.9 / 96.9: CR 23 episodes better, 15 worse (p
    0.26), SR 10 won, 13 lost; offsets 3-6 then gave 82.4 / 71.8 / 93.8, 75.3 / 72.9 / 95.3,
    78.8 / 67.1 / 95.3 and 78.8 / 68.2 / 95.3 against 81.2 / 64.7 / 92.2, 77.6 / 72.9 / 96.9,
    77.6 / 65.9 / 93.8 and 81.2 / 64.7 / 93.8, and over offsets 0-6 CR is 37 episodes better
    and 35 worse, SR 21 won and 26 lost. Not the default."""
    turn_pace: float = 0.0
    """Radians, 0 (off, the default): the survey and look-around turns (`survey`,
    `survey_pair`, `seek_named`) go at most this far past the heading of the frame the judge
    was last asked on, then hold still (`PlanStatus.LOOK`) until it is asked on a frame at the
    new heading, so the asked frames cover the whole turn with the camera's 90 degrees (1.57
    rad). A named addition. Unpaced, a query is asked only when the last answer arrives, 1-3 s
    later at the simulated judge's lag, and at `MPCConfig.rotate_speed` (0.8 rad/s) the turn
    sweeps 0.8-2.4 rad between asked frames: traced on dynanav85 warehouse 14 of offset 7, the
    survey asked on headings -0.05 and 2.35 rad, and the box 1.52 rad off the start was never
    in a judged frame (it stands behind a rack there, so pacing did not find it either). On
    the 100 pass-between episodes of offsets 0-9 (session 33, `scripts/eval.py
    --instruction=pass_between --set turn_pace=1.2`, scratch runs), against the defaults'
    records: SR 89 -> 79, compliant 71 -> 73 (outdoor 1 ran out of time at 5 offsets: the holds
    lengthen every survey); at 1.5: SR 89 -> 88, compliant 71 -> 74 (12 won, 9 lost),
    episodes with a collision 74 -> 72. Only pass-between episodes can change, so at 1.5 the whole suite's
    compliance would be >= 90 at offsets 2 and 8 and 89.1 at offset 3: a reshuffle within the
    noise, not a gain. Off, then, on this benchmark; a judge slower than the simulated one
    leaves wider blind sectors, and a deployment with one may want it."""
    turn_pace_wait: float = 3.0
    """Seconds a paced turn holds for one asked frame at most before it turns on regardless
    (the simulated judge's lag is at most 3 s)."""
    survey_pair: bool = True
    """The survey turn (as `survey`) only for an instruction that names a pass-between pair,
    from the first answer that says so (`JudgeAnswer.pair_classes`; a named addition). The
    pair stands off the robot's shortest way (`envs.scenes.common._pass_between`), so the
    robot drove past pairs it had never seen: at session 21's defaults 19 of the 40
    pass-between episodes of dynanav85 offsets 0-3 broke their instruction. Measured on those
    40 (session 22): `survey=true` gave compliant 29 against 21, SR 34 against 28, collided 29
    against 28. A variant that skipped the turn when a member was seen first and ended it once
    the gate was fixed gave compliant 28, SR 29 (why the full turn does better was not
    traced). At this default (`docs/results/dynanav85_epyc*/mpc_session22.*`, session 22): compliant 30
    against 21 (11 won, 2 lost), SR 32 against 28 (9 won, 5 lost: 4 of them at offset 3;
    traced in its warehouse 6, the 10 s turn among people was followed by a 20 s standoff
    with them), with a collision 29 against 28; the other 300 episodes' records are
    unchanged."""
    pool_surfaces: bool = False
    """Pool the judge's surface verdicts by label over the episode (`pool_surface_verdicts`, a
    named addition, off by default: the paper's maps take each pivot answer's s_c as it
    comes): each answer's score for a label becomes the median of every score the episode's
    answers gave that label so far. A VLM's scores vary from call to call, and M_in,cur =
    gamma^-1 M^T (1 - M^C) puts a surface near tau: grass at 0.5 is 0.385 against tau 0.35,
    so one answer in three under the oracle's score noise (sigma 0.1) blocked all the grass
    in view, and the route memory's way through it came and went (traced in outdoor 9 and
    outdoor 1 of dynanav85 offset 2; with no score noise that offset's outdoor SR was 9 of 10
    against 4 of 10). Measured on dynanav85 (session 18, AMD EPYC), SR / CR / compliance on
    against off: offset 0 69.4 / 67.1 / 85.9 against 71.8 / 69.4 / 84.4, offset 1 68.2 /
    60.0 / 90.6 against 72.9 / 65.9 / 90.6, offset 2 60.0 / 72.9 / 87.5 against 57.6 / 69.4
    / 82.8, offset 3 62.4 / 74.1 / 82.8 against 63.5 / 75.3 / 87.5. Over the 340 episodes
    outdoor SR won 9 and lost 3, but the hospital and the warehouse, whose surfaces all
    score 1.0, 0.7 or at most 0.2, lost 20 and won 8 (SR net -5 episodes, compliance +1,
    episodes with a collision -5), so it is off (`docs/results/dynanav85_epyc*/
    mpc_pool_surfaces.*`)."""
    surface_memory: bool = False
    """Ground the surface labels of every answer so far, not only the newest pivot's (a
    named addition: the paper's current-frame refresh segments the pivot's categories, and
    Eq. (1) gives a pixel no category names a traversability of 0). Each remembered label
    keeps the score of the newest answer that named it; the newest pivot's own verdicts come
    first. Without it a pivot that showed no floor, or only one of the floors round a door,
    made every current frame of the next 1-3 s block the ground it did not name: traced in
    hospital 1 of dynanav85 offset 2, a pivot facing a room's wall named no surface, the
    corridor's tile and carpet beyond the door then scored 0 in every current frame, and the
    robot turned on the spot for 30 s. Off by default: measured with `unnamed_ground` "route"
    on dynanav85 (session 20, AMD EPYC), SR / CR / compliance on against off: offset 0 68.2 /
    77.6 / 76.6 against 67.1 / 77.6 / 79.7, offset 1 69.4 / 62.4 / 85.9 against 67.1 / 61.2 /
    89.1, offset 2 64.7 / 75.3 / 92.2 against 64.7 / 72.9 / 89.1, offset 3 70.6 / 72.9 / 89.1
    against 69.4 / 72.9 / 90.6 (`docs/results/dynanav85_epyc*/mpc_surface_memory.*` and
    `mpc_session20.*`). Over the 340 episodes SR 68.2 against 67.1 (outdoor 31 of 40 against 27), CR
    72.1 against 71.2, compliance 85.9 against 87.1, with 8 forbidden-terrain violations
    against 4: a remembered forbidden surface keeps its noisy score (up to ~0.2) where Eq. (1)
    would give 0, which narrows its blocked edge after the smoothing. A hallucinated surface
    verdict (the oracle's noise names an unseen surface with a random score) is remembered
    too, until an answer that sees the surface replaces it."""
    unnamed_ground: str = "route"
    """What becomes of ground the current frame shows but no pivot category names (a named
    addition; "blocked" is the paper's reading). Eq. (1) gives such a pixel M^T = 0, so a
    surface the pivot did not show (the carpet beyond a door, the next room's floor) reads
    as forbidden in every current frame until an answer names it, and the route memory
    records it as blocked long after. Traced in hospital 1 of dynanav85 offset 2 (a start in
    a side room): with "blocked", at 12 s the memory held a blocked band across the corridor
    outside the door, on tile and carpet the robot had passed over, there was no route, and
    the robot turned in the room until the timeout; with "route" it was in the corridor at
    12 s on a 14.4 m route and reached the goal at 44.8 s. Restricted to unnamed surfaces
    inside the coverage (the FOV-edge cells below recorded as before) it still failed, and
    offset 2 as a whole gave 56.5 / 69.4 / 84.4, close to "blocked": the false walls were
    mostly those edge cells. Unnamed ground is a current BEV cell where a depth pixel meets
    the ground (`grid.depth_ground`) and the pivot's categories claim less than
    `unnamed_mass` of the pixel mass (the segmenter's P_c summed and resampled to the cell as
    BEV(.) does). That includes the 20-30 ground cells per frame the depth meets just outside
    the AC map's coverage, at the edges of the field of view, where M_score,cur is 0 because
    the map has no value: "blocked" recorded them as blocked, so every turn on the spot drew
    false walls into the route memory until the cells were seen again inside the view. With
    the memory kept to judged ground, a robot that no way lets through (the blocked-sidewalk
    scenario under "never step onto the grass") makes one more short approach to the
    blockage before it holds still: it moved more than 0.3 m in the 5 s before 40 s, and held
    still from 38 s on (`scripts/demo_instruction.py` and its test now run 45 s).

    * "blocked": as Eq. (1), in the MPC grid and in the route memory.
    * "route" (default): the route memory does not record it (neither free nor blocked, so a
      route may still be planned through it); the MPC grid keeps Eq. (1)'s 0, so the robot
      never drives onto a surface before an answer has judged it. Measured on dynanav85
      (session 20, AMD EPYC; `docs/results/dynanav85_epyc*/mpc_session20.*` against session 18's
      defaults, "blocked", `mpc_session18.*`), SR / CR / compliance: offset 0 67.1 / 77.6 /
      79.7 against 72.9 / 69.4 / 84.4, offset 1 67.1 / 61.2 / 89.1 against 70.6 / 63.5 / 90.6,
      offset 2 64.7 / 72.9 / 89.1 against 57.6 / 68.2 / 81.2, offset 3 69.4 / 72.9 / 90.6
      against 63.5 / 75.3 / 87.5. Over the 340 episodes SR 67.1 against 66.2 (hospital 49
      against 44), CR 71.2 against 69.1 (collision events 710 against 747, with people 670
      against 678: the robot travels farther), compliance 87.1 against 85.9.
    * "unknown": also the MPC grid drops it from the current coverage (the carried pivot map
      holds it if it covers it, else it is unknown: costly, and no rollout goes farther into
      it than `MPCConfig.unknown_max_range`, but the robot may creep into it a metre at a
      time before an answer judges it). Measured with `surface_memory` on dynanav85 (session
      20, AMD EPYC; `mpc_unnamed_unknown.*`), SR / CR / compliance: offsets 0 / 1 / 2 / 3
      68.2 / 76.5 / 78.1, 70.6 / 62.4 / 85.9, 60.0 / 76.5 / 87.5, 69.4 / 72.9 / 87.5; over the
      340 episodes SR 67.1, CR 72.1, compliance 84.8, 7 forbidden-terrain violations against
      the default's 4.

    Obstacles' pixels are not ground, so their conservative shadow stays blocked either way."""
    unnamed_mass: float = 0.5
    """A ground cell is unnamed (`unnamed_ground`) where the pivot's categories' P_c, summed and
    resampled to the cell as BEV(.) does, are below this."""
    ground_memory_s: float | None = 10.0
    """Seconds judged-forbidden ground stays blocked in the MPC grid after it leaves the current
    view (renewed while the robot stands within `ground_memory_hold` of it;
    `recast_policy.planning.ground_memory`, a named addition: the paper's current-frame
    refresh holds only what the current frame sees). None: off, the grid falls back to the
    carried pivot map or unknown ground there. Measured on dynanav85 offsets 0-3 (session 24,
    against session 23's defaults, `docs/results/dynanav85_epyc*/mpc_session23.*`), SR /
    compliance: 71.8 / 92.2, 75.3 / 93.8, 69.4 / 93.8, 68.2 / 92.2 against 71.8 / 87.5,
    72.9 / 93.8, 70.6 / 93.8, 68.2 / 93.8: the three forbidden-terrain violations of offset 0
    mended (office 10's rug corner in the blind zone, outdoor 2's flower bed edge that fell back
    to the pivot's carried score, hospital 6's wet floor); hospital 6, which had reached the goal
    only by cutting across the wet floor, now fails within the limits."""
    ground_memory_hold: float = 1.0
    """Metres round the robot within which every frame renews the time of the cells the ground
    memory still holds, so they do not expire while the robot stands by them
    (`GroundMemory.hold_radius`; the camera sees the ground only from ~0.56 m ahead and within
    its 90 degrees, so what lies round the robot's base is never judged again while it stands
    there). 1 m: `MPCConfig.unknown_max_range`, the r_cur window's near edge. 0: off. Measured
    on dynanav85 offsets 0-3 with `soft_people` and `forbidden_margin` (session 28,
    `docs/results/dynanav85_epyc*/mpc_session28.*` against `mpc_soft_margin.*`): 335 of 340 records
    identical, two outcomes changed: hospital 6 of offset 3 now reaches the goal without
    entering the wet floor, outdoor 5 of offset 1 (preferred terrain) no longer reaches it."""
    ground_memory_score: float = 0.25
    """A surface whose verdict (the pivot's score) is below this counts as forbidden for the
    ground memory (`ground_memory_mass`)."""
    ground_memory_mass: float = 0.25
    """The ground memory records a judged cell as forbidden when the current map blocks it
    (BEV(M^T) below the current cells' hard threshold) and at least `ground_memory_mass` of its
    P_c mass lies on surfaces whose verdict (the pivot's score) is below `ground_memory_score`:
    the surfaces the judge forbids (an instruction's forbidden surface scores 0, water 0, a
    flower bed or an oil spill 0.1, each with the judge's noise: the oracle's sigma is 0.1, so
    0.25 is 2.5 sigma above a forbidden surface and below grass, 0.5), not those it only
    dislikes. Under "stay on X" the others' scores are multiplied by 0.3, so grass (0.15) counts
    as forbidden there, as the current map's tau already treats it. At 0.15 a flower bed judged
    0.18 in one answer (outdoor 2 of offset 0) was not recorded, and the robot crossed its edge.
    The first version recorded every cell with BEV(M^T) below the hard threshold (tau 0.35); measured on
    dynanav85 offsets 0-2 (session 24) it mended every forbidden-terrain violation of offset 0
    (compliance 92.2 against 87.5) but gave SR 70.6 / 71.8 / 68.2 against 71.8 / 72.9 / 70.6,
    the losses mostly in outdoor and preferred-terrain episodes, where a noisy grass verdict
    (0.5, noise sigma 0.1) or a preferred surface's others (x 0.3) fall below tau and were
    remembered as forbidden for `ground_memory_s`. Recording by the surfaces' verdicts alone (at
    least half the mass below `ground_memory_score`, without the M^T test) gave offset 0 SR 69.4,
    compliance 90.6, and missed the rug's corner in office 10 (its edge cells hold less than half
    rug mass, yet M^T below tau)."""
    forbidden_margin: float = 0.1
    """Metres: a rollout whose centre comes this close to ground the ground memory holds as
    judged forbidden (`ground_memory_mass`; this frame's judgement or a remembered one) is
    infeasible, except within `MPCConfig.semantic_margin_free` of where the robot stands when
    it stands in the margin (`planning.grid.with_margin`; a named addition, as
    `MPCConfig.semantic_margin`, which rings every cell the map blocks, walls' and unnamed
    ground included). The metric tests the robot's centre, and the tracked path is not the
    planned one to the centimetre: with `soft_people` on and no margin, the robot's centre
    entered a forbidden patch in 7 dynanav85 episodes over offsets 0-3 (session 27; one
    traced, warehouse 10 of offset 2: it ran along the oil spill's edge between it and a wall,
    0-2 cm inside). With 0.1 (the default since session 28, with `soft_people`):
    forbidden-terrain compliance 63 of 64 over offsets 0-3 against 57 without it, SR on those
    64 episodes 50 against 54 (`docs/results/dynanav85_epyc*/mpc_soft_margin.*`). The one
    violation, hospital 6 of offset 3 (compliant without the margin), came after the robot had
    stood 25 s beside the wet floor and the memory had let its edge go; with
    `ground_memory_hold` (the defaults, `mpc_session28.*`) 64 of 64, SR 51. 0: off. Needs the ground
    memory."""
    keep_away_memory: bool = True
    """Remember each keep-away object's hole core in the world frame and keep it blocked in the
    MPC grid after the object leaves the view (`_remember_zones`, `grid.with_zones`; a named
    addition: the paper's M^C holds only what the current frame sees). Without it the robot
    cut the corner past objects beside it: 5 of 15 keep-away episodes violated, all by
    0.01-0.05 m, and widening the hole (`keep_away_margin` 0.3) left those distances as they
    were."""
    zone_gate: float = 1.5
    """Metres: a keep-away detection within this of a remembered zone of its label moves it."""
    keep_away_extent: float = 1.25
    """A keep-away hole's radius grows by this times the object's half-width hw (`_holes`): hw
    reaches the side faces of a square footprint, sqrt(2) hw its corners."""
    keep_away_margin: float = 0.15
    keep_away_surface: bool = True
    """Keep-away zones from the object's own surface (`_surface_points`, a named addition): the
    depth pixels inside its box, lifted to the body frame, at obstacle height and within the
    box's metric half-width (+0.5 m) of its ground point, are remembered in the world frame
    (0.1 m voxels), and the cells within the judge's radius + the robot's half-width +
    `keep_away_surface_margin` of any of them are blocked (`grid.with_zones`, the route's
    zones). The M^C hole of the object then stays the paper's: at its ground point, with the
    judge's radius. Without it the zone is one disc round the object's
    estimated centre wide enough for the object's corners, which blocks, beside an elongated
    object such as a hospital cart or a fence, ground the instruction allows (traced in
    hospital 1 of dynanav85: a cart against the corridor wall closed the corridor, and the
    route went through the side rooms' unseen space until the timeout). Measured on the
    frozen dynanav85, SR / CR / compliance, offset 0: 70.6 / 69.4 / 85.9 on, 65.9 / 68.2 /
    85.9 off (4 successes won, none lost; keep-away violations 2 of 15 either way); held-out
    offset 1: 65.9 / 64.7 / 76.6 on, 63.5 / 62.4 / 76.6 off (3 won, 1 lost). A margin of
    0.05 m instead of 0.1 let office 24 pass a printer at 0.95 m of its 1.0 m."""
    keep_away_surface_margin: float = 0.1
    """Metres added to a judge-given keep-away radius (besides the object's half-width): the
    hole's flat core is where the cost is 0, the skirt outside it is still crossed."""
    keep_away_shadow: float = 0.3
    """Metres behind a keep-away object's seen surface that join its zone (`_surface_points`, a
    named addition, session 18; 0: off): each surface point is repeated every 0.1 m along its
    viewing ray out to this depth, so the faces the camera did not see (the object's far
    corners, which the robot passes once it is beside the object) are kept away from too.
    Without it, tracking the MPC's own path (`MPCConfig.tracker`), the robot came within
    0.67 m of a 0.8 x 0.6 m printer it was told to keep 1.0 m from, past the far corner
    (`test_a_keep_away_class_stated_from_the_instruction_is_kept_away_from_before_its_verdict`);
    with 0.3, 1.24 m. Measured on the 15 keep-away episodes of each of dynanav85's offsets 0-3
    (session 18): SR 33 of 60 against 35 without, compliant 60 of 60 either way, episodes
    with a collision 47 against 50; at 0.5, SR 34 and compliant 59 (a forklift passed at
    1.20 m of 1.2)."""
    person_depth: float = 0.0
    """Metres a tracked person's centre lies beyond their detection's ground point, along the
    camera's ray (`runtime.people.person_centres`; a named correction, off by default). The
    box's bottom row meets the ground at the person's near side, 0.18-0.25 m (the drawn body
    is a 0.36 x 0.5 m box) short of the centre that every people rule assumes, so at 0 the
    people terms keep that much more room in front of people than their margins say. At 0.25
    (one body radius, `MPCConfig.person_radius`), measured on dynanav85 (session 25, AMD EPYC,
    against `docs/results/dynanav85_epyc*/mpc_session24.*`): SR / compliance / episodes with a
    collision, offset 0: 59 / 59 / 64 of 85 against 61 / 59 / 63; offset 1: 63 / 57 / 57
    against 64 / 60 / 55 (offsets 2 and 3 not run): the people margins were measured with
    the bias in them. M^C holes stay at the ground points, as the paper draws them."""
    person_point: str = "bottom"
    """Where a person's detection is measured before `person_depth` pushes it to the centre
    (a named addition, session 52): "bottom", the detector's ground point (the box's bottom
    row, `grounding.geometry.box_ground_points`, as every other object); "surface", the
    nearest surface of the box's torso band (`grounding.geometry.box_surface_points`: the
    walker's feet and the image's bottom edge leave it). Offline on every third episode of
    dynanav85 offset 0 (`scripts/diag_tracker.py`, the same detections), each pushed 0.2 m on:
    median error of the detections 0.08 m against 0.15 m, the tracks' 0.14 m against 0.19 m,
    false tracks 203 against 352; the velocity error stays 0.48 m/s against 0.50. Off by
    default: closed loop it did not pay (`docs/results/dynanav85_avx512*/mpc_person_surface02.*`,
    offsets 0-1: CR 115 of 170 episodes against 114, SR 141 against 143, compliant 118
    against 120; nor under the expert's planner, `mpc_expert_planner_surface02`)."""
    escape_people: float = 0.0
    """Metres: with the escape rule on (`MPCConfig.escape_slack`), only the depth-obstacle cells
    within this distance of a person (this frame's detections at their centres and the
    tracks) may be left by a footprint disc that starts on them (`planning.grid.
    escapable_near`); 0: every depth-obstacle cell, as the rule alone. A named addition aimed
    at the robot frozen beside a person: on 8 failed hospital episodes of dynanav85 offset 3
    (session 26), 55 of the 89 STOP_INFEASIBLE decisions (of 845) had a footprint disc on a
    depth obstacle's inflation with a person within 1.2 m of the robot, which then cannot
    step away from them. Depth cells farther than this from everyone (a wall, a shelf) are
    never left this way. Needs `mpc.escape_slack`. At 1.0 with `mpc.escape_slack` 0.05
    (session 26, `docs/results/dynanav85_epyc_offset*/mpc_escape_people.*`) on offsets 2 and
    3: SR / CR / compliance 68.2 / 78.8 / 93.8 and 65.9 / 72.9 / 90.6 against 69.4 / 77.6 /
    93.8 and 68.2 / 72.9 / 92.2. On hospital 5 and 19 of offset 3 the frozen decisions went
    (12 and 20 to none), and both episodes still failed."""
    soft_people: bool = True
    """People as soft costs only (a named departure from the paper's M^C for people; on by
    default since session 28, with `forbidden_margin`, see below). The paper cuts every object
    the judge calls a collision risk out of M^C, people included, and the depth layer blocks
    every surface; both make a rollout that touches a person's inflated disc infeasible, so
    near people the robot stops (`STOP_INFEASIBLE`), backs off or creeps (session 26: on 8
    failed hospital episodes of dynanav85 offset 3, 55 of 89 infeasibility stops and 87 of 115
    back-offs had a person within 1.2 m). With this on, the MPC grid leaves detected people
    out: their M^C holes of the default radius (`person_radius`; a larger one stays, which
    only a yield's judge radius with `yield_hole_radius` None gives) are not stamped into the
    maps the grid is built from, and the depth points on them (`soft_people_radius`) leave the
    depth layer of the current and the pivot frame, the route memory's included. The cells
    whose ground-plane projection reads a person's body (M^T of an unlabelled pixel, 0: the
    person seen as forbidden ground; `planning.grid.person_cells`) leave that frame's
    coverage, the current's and the pivot's, so the ground a person hides is the carried
    pivot's where it saw it, else unknown, not blocked. Keeping the current value where the
    pivot did not see it (measured, session 27, offset 3 with `soft_people_yield` off: SR / CR
    / compliance 71.8 / 71.8 / 89.1) kept most of the freeze. The tracked people's predictions
    in the MPC's people term (`MPCConfig.w_people`, `w_people_hard`) are then all that keeps
    the robot off them, as a social-navigation cost does; the veto and the infeasibility rules
    keep guarding against static obstacles and against people the detector misses (their depth
    blobs stay). Measured on dynanav85 (session 27, AMD EPYC;
    `docs/results/dynanav85_epyc*/mpc_soft_people*.*`), SR / CR / compliance at offsets 0-3
    with `soft_people_yield` off: 80.0 / 72.9 / 90.6, 80.0 / 63.5 / 95.3, 68.2 / 80.0 / 85.9,
    72.9 / 69.4 / 89.1, against session 24's defaults' (`mpc_session24.*`) 71.8 / 74.1 / 92.2,
    75.3 / 64.7 / 93.8, 69.4 / 77.6 / 93.8, 68.2 / 72.9 / 92.2: SR 256 of 340 against 242,
    compliant 231 of the 256 instructed against 238. The compliance lost is mostly forbidden
    terrain (57 of 64 against 63: the robot's centre grazed the patch). With people soft under
    a yield too, offsets 2 and 3: 71.8 / 80.0 / 82.8 and 80.0 / 68.2 / 85.9. Success rises
    most in the hospital (offset 3: 48 to 68-80). With `forbidden_margin` 0.1 and
    `ground_memory_hold` 1 m as well (session 28, the defaults since;
    `docs/results/dynanav85_epyc*/mpc_session28.*`): 80.0 / 75.3 / 93.8, 76.5 / 65.9 / 96.9, 68.2 / 80.0
    / 89.1, 71.8 / 68.2 / 92.2, SR 252 of 340 against 242 with none of the three, compliant
    238 of 256 against 238 (forbidden terrain 64 of 64 against 63), with a collision 246
    against 246. False: the paper's hard people."""
    soft_people_yield: bool = False
    """Whether `soft_people` holds under a yield instruction too (a judge gave people a
    radius, as `standing_verdicts` records it: False needs it); False (the default): people
    stay hard in the grid, as the paper's M^C makes them, while the robot yields to them.
    True, on dynanav85 (session 27): the 13 yield episodes SR 7 and compliant 9 at offset 2, 6
    and 10 at offset 3, against 4 and 11, 0 and 12 with False. Again with the yield stated
    from the instruction (`instruction_yield`, session 29, scratch runs, offsets 0-2's 39
    yield episodes): SR 24 against 16, compliant 32 against 37, with a collision 37 against
    34 (the robot nearer people turns into those beside it, out of the camera's view)."""
    soft_people_radius: float = 0.6
    """Metres round a detected person's ground point within which the depth points inside
    their box count as the person's (`planning.grid.person_points`) under `soft_people`."""
    soft_people_pad: float = 0.1
    """Fraction of a person's box width and height added on each side before `person_points`
    reads it: a box is tighter than the body at its edges (the simulator's boxes cut a few
    pixels at the image border), and the points so missed would dilate back into a blob."""
    person_slow_distance: float = 2.0
    """Within this distance (m) of a person ahead (|bearing| < 60°) the speed is scaled by
    `person_slow_factor` (people do not keep still; a slower robot gives both time)."""
    person_slow_factor: float = 0.5
    """Measured on dynanav85 (offset 0, session 12): 1.0 (no slowing) gives SR / CR /
    compliance 69.4 / 68.2 / 81.2 against 69.4 / 71.8 / 90.6 at 0.5 (compliance 8 episodes
    lost, 2 won; `docs/results/dynanav85/mpc_person_slow_off.md`). Measured again at session
    37's defaults with the exposure metric (session 42, `scripts/diag_plan_time.py --set
    person_slow_factor=1.0`, `docs/results/dynanav85_epyc*/diag_plan_time_person_slow_off.*`):
    offset 0 80.0 / 72.9 / 90.6 and exposure 6.9 s against 82.4 / 74.1 / 92.2 and 7.9 s; offset
    1 84.7 / 63.5 / 95.3 and 6.4 s against 83.5 / 68.2 / 93.8 and 7.3 s; offset 2 77.6 / 67.1 /
    92.2 and 6.3 s against 72.9 / 65.9 / 92.2 and 7.1 s (CR 10 episodes better, 6 worse; SR 12
    won, 9 lost). The steps this slow-down scales hold 1.4-1.5 s of exposure and 27-40
    collision onsets per 85 episodes at offsets 0-2; without it about a second of that goes.
    Kept: the CR gain is within an offset's churn, compliance falls to 90.6 at offset 0, and
    session 30 found it below 90 without the slow-down at offset 2 (older defaults)."""
    person_slow_uninstructed: bool = False
    """Whether the `person_slow_factor` slow-down also holds in an episode without an
    instruction (session 30: off). Its measured use is the instruction's: at 1.0 everywhere
    (dynanav85 offsets 0-3, `docs/results/dynanav85_epyc*/mpc_person_slow_off_session30.*`)
    SR 262 of 340 against 256, compliant 233 of 256 against 241 (offset 2 87.5 %). Without an
    instruction it only lengthens the time among people, who walk into a slow robot: on the 84
    uninstructed episodes of offsets 0-3 without it SR 77 against 74, with a collision 53
    against 60; on those of offsets 4-7, which no earlier choice had seen (`scripts/eval.py
    --instruction=none --seed-offset=4..7`), SR 78 against 74 (5 won, none lost), with a
    collision 48 against 51, time 2248 s against 2461."""
    person_slow_yield_only: bool = False
    """Whether, in an instructed episode, the `person_slow_factor` slow-down holds only once the
    judge has answered a yield (a person radius: the robot gives way to people), not under an
    instruction about terrain, objects or gaps. A slower robot spends longer among people, who
    walk into it (session 41: capping the privileged expert's speed at 0.6 m/s doubled its
    collision rate, and capping it only within 1.5 m of a person raised it from 35.3 to 50.6,
    `scripts/diag_expert_ladder.py`). Off by default. On (session 41,
    `docs/results/dynanav85_epyc*/mpc_slow_yield_only.*`), SR / CR / compliance at dynanav85
    offset 0 83.5 / 72.9 / 93.8 (32.7 s per episode, exposure 7.4 s) against the defaults' 82.4
    / 74.1 / 92.2 (33.7 s, 7.9 s), CR 3 episodes better and 2 worse; at offset 1 83.5 / 62.4 /
    95.3 (32.7 s) against 83.5 / 68.2 / 93.8 (34.2 s), CR 5 better and none worse; at offset 2
    75.3 / 68.2 / 92.2 (35.2 s) against 72.9 / 65.9 / 92.2 (36.1 s), CR 1 better and 3 worse.
    Not the default: 9 episodes better and 5 worse over three offsets is within the churn.
    Measured again on all 850 episodes of offsets 0-9 (session 49, AVX-512 machine,
    `docs/results/dynanav85_avx512*/mpc_slow_yield_only.*`): 82.5 / 66.6 / 93.0 against the
    defaults' 80.7 / 65.3 / 94.1, exposure 6.6 s against 7.1 s; SR 35 won and 20 lost (p
    0.058), CR 27 better and 38 worse, compliance 4 won and 11 lost (below 90 at offsets 6
    and 7). Less time near people, yet not fewer collisions."""
    yield_margin: float = 0.3
    """Metres beyond a judge-given person radius (a yield instruction) within which a person
    ahead (|bearing| < `yield_cone_deg`) holds the robot still: the ground point lies on the
    person's near side, and the robot needs a moment to stop."""
    yield_hole_radius: float | None = 0.5
    """Caps the M^C hole radius the judge gives a person (at least `person_radius`; the oracle
    gives people a radius only under a yield instruction: its distance, 1.5 m), and leaves the
    yield to the yield rules that keep the robot from moving toward the people it gives way to
    (`yield_in_mpc`, `yield_creep`, `yield_cap_always`): a named departure from the paper's
    M^C, which takes the judge's radius. None: the judge's radius. Why: a 1.5 m hole plus its skirt
    shuts a 3 m corridor for anyone in it, so under a yield the robot turned, backed off and
    waited in every crowd (`test_a_yield_lets_the_robot_creep_past_a_person_a_wide_hole_shuts_out`).
    Measured in session 21 on the 52 yield episodes of dynanav85 offsets 0-3 (the only
    episodes it touches): with the judge's radius SR 11, compliant 46; with 0.5 alone SR 22,
    compliant 39 (the robot came close enough to people who stepped into the yield zone
    between two decisions to break it); 1.0 gave 19 and 42; 0.5 with `yield_track_every_step`
    and `yield_cap_always` (the defaults) 18 and 47 (`scripts/eval.py --instruction=yield`,
    offsets 0-3: 4 / 8 / 5 / 1 of 13 against 3 / 4 / 3 / 1). Without the instruction the same
    52 episodes reach SR 33, so the yield still costs 15 successes."""
    yield_cap_always: bool = True
    """Under a yield instruction (`yield_in_mpc`), cap every command's speed toward the people
    held for (`yield_creep`, `_yield_cap`), not only in a Δ whose decision found someone in the
    zone: a person who steps into it between two decisions (seen by `yield_track_every_step`)
    slows the robot at once. False: session 20's behaviour. Traced in session 21: of the 7
    episodes that newly broke their yield with `yield_hole_radius` alone, the robot drove at
    0.5-0.8 m/s toward someone who came within 1.5 m from the edge of the view and was held
    for only at the next decision, too late to slow within the metric's 0.5 s."""
    yield_blind_speed: float = math.inf
    """m/s: under a yield instruction (a judge gave people a radius), the highest forward speed
    of a command that turns faster than `yield_blind_turn` (a named addition; inf: no cap). The
    camera sees 45° either side, the yield zone reaches further round, and a turn sweeps ground
    the camera has not shown into the robot's way: traced on dynanav85 offsets 8 and 9
    (hospital 5, 20 of offset 8, hospital 11 of offset 9), the robot turned at 0.5-0.9 rad/s
    while driving at 0.7-1.0 m/s toward a person beside it at 90-110°, never seen, who was in
    the yield zone and 1.2-1.5 m away before the camera showed them. Measured on the yield
    episodes (session 31, `scripts/eval.py --instruction=yield --set yield_blind_speed=...`,
    scratch runs, against the records of `docs/results/dynanav85_epyc*/mpc.*`): at 0.3 m/s
    with a 0.3 rad/s turn, offsets 8-9 SR 4 / compliant 24 of 26 against 10 / 19; at 0.5 m/s
    with 0.4 rad/s, offsets 8-9 SR 8 / compliant 24 against 10 / 19, but offsets 0-3 SR 15 /
    compliant 47 of 52 against 19 / 49 (the slower turns led into standoffs that timed out):
    not adopted."""
    yield_blind_turn: float = 0.3
    """rad/s of |yaw rate| above which `yield_blind_speed` caps a command."""
    yield_cone_deg: float = 65.0
    yield_away_speed: float = 0.3
    """m/s: a person walking away from the robot faster than this does not hold it."""
    yield_creep: float = 0.15
    """m/s of the robot's speed *toward* a person it yields to (v cos(bearing), at every
    command from the tracks carried to its pose) that a yield still allows (a named addition;
    the metric counts a yield broken above 0.2 m/s toward someone within the instruction's
    distance ahead): the robot creeps and may leave sideways instead of standing still. 0:
    hold still while anyone is there. 0.15 (the default since session 13) is the cap of
    `yield_in_mpc`. Before, with the hold, it did not pay: at 0.1 on the
    frozen dynanav85 (offset 0) the 13 yield episodes gave SR 4 of 13 as without it
    (warehouse 20 won, warehouse 4 lost at the timeout), yield violations 3 as without it, one
    collided episode more (SR / CR / compliance 69.4 / 72.9 / 90.6 against 69.4 / 71.8 /
    90.6); on offset 1's 13, SR 3 and compliance 13 of 13 either way. The yield episodes fail
    for other reasons: crowds at the start (hospital) and the short-move rotation rule."""
    yield_in_mpc: bool = True
    """A yield instruction inside the MPC instead of a hold (a named addition, session 13):
    rollouts are charged for moving toward the people it names (`MPCConfig.w_yield`), a plan
    that gains no ground while they stand ahead waits facing them (backing off from those
    walking at the robot) instead of turning away to search, and each command's speed toward
    them is capped at `yield_creep`. False: the hold above (with `yield_creep=0`, session
    12's behaviour). Measured on session 13's machine (AMD EPYC, AVX2) against that behaviour:
    on dynanav85 offset 0, SR / CR / compliance 68.2 / 74.1 / 92.2 against 67.1 / 74.1 / 90.6
    (only the 13 yield episodes differ: outdoor 4 won, hospital 14 kept its instruction and
    lost its collisions, hospital 2 gained one); on the 39 yield episodes of offsets 0, 1 and
    2, SR 8 against 5 (none lost), compliant 36 against 33, episodes with a collision 32 as
    before (`docs/results/dynanav85_epyc/`)."""
    route: RouteConfig | None = field(default_factory=RouteConfig)
    """The route memory (`recast_policy.planning.route`, a named addition to the method): what
    the robot has seen, in the world frame, and a Dijkstra route through it that the MPC
    follows. None: the memoryless planner (the pivot map carried by odometry only)."""
    gate_beyond: float = 1.0
    """Metres past the instructed pass-between pair ("through") the route aims at before it
    turns to the goal."""
    gate_fence: float = 6.0
    """Metres of the fences on the pair's outer sides that keep the route from going round
    (4.0 before: measured, the route left a fence's end and the robot went round the pair)."""
    gate_through: bool = True
    """A route to the gate's target beyond the pair that does not cross the segment between
    the pair's estimated ground points goes round the fences' ends, not through the gap; True
    counts it as no route to the gate: `gate_approach`, else `gate_hold`, `gate_look`, then the
    goal's (a named addition; False: any route to the target). Not applied once the
    robot has crossed (`gate_past`). Traced on dynanav85 warehouse 14 of offset 2 (session 36):
    with the gap blocked in the memory after a collision there, the route to the target went
    10 m round, and each time the robot crossed the line through the pair on the way the
    gate's side flipped and so did the route, for 40 s until time ran out. On the 100
    pass-between episodes of offsets 0-9 (`scripts/eval.py --instruction=pass_between --set
    gate_through=true`, at the other defaults): SR 92 against 89 (warehouse 22 of offset 1,
    outdoor 6 of offset 5, office 6 of offset 6, office 22 of offset 7 won; outdoor 1 of offset
    6 lost), compliant 80 against 81 (warehouse 14 of offset 2 won; office 1 of offset 2 and
    outdoor 6 of offset 4 lost), with a collision 72 against 71; not adopted then. With
    `gate_approach` and `gate_min_width` (session 37, the same runs at 3edbf2e,
    `docs/results/dynanav85_epyc*/mpc.*`): SR 92 against 89 (office 1 and warehouse 14 of
    offset 2, office 22 of offset 7 won; none lost), compliant 83 against 81 (warehouse 14 of
    offset 2, office 22 of offset 7 won; none lost), with a collision 72 against 71 (office 6
    of offset 6): the default since then."""
    gate_approach: float = 0.6
    """With `gate_through`, a route round the pair is replaced by the route to the point
    `gate_beyond` short of the gap's middle on the robot's side (the expert's first sub-goal)
    while the robot is farther than this (m) from it, and within it by a straight guide through
    the gap's middle to the target (the straight-line distance as the MPC's field; the grid
    and the veto still read the current map); with no route to that point the held route
    (`gate_hold`, `gate_look`) stands in as before (a named addition; 0: neither). Traced on
    dynanav85 (session 37), with `gate_through` alone: in office 1 of offset 2 the route to the
    target went round a fence's end from 27 s on, counted as none, and after `gate_hold` the
    goal's route took the robot away; in outdoor 1 of offset 8 the robot stood 0.6 m from the
    gap, the grass between the stones blocked in the memory, the route went 10 m round, and
    it faced the gap for 8 s and then took the goal's route. Both then never passed between;
    both pass between with the approach."""
    gate_min_width: float = 0.6
    """Metres: a pass-between pair whose two ground points lie closer than this makes no gate
    (a named addition; 0: any pair). The robot cannot pass between such a pair, and the judge's
    "through" answer can name two detections of one object: traced in the survey scenario of
    `tests/runtime/test_navigator.py` (session 37), two boxes on one plant 0.28 m apart made a
    gate, and with `gate_through` the robot circled that plant until it stuck against it."""
    gate_past: float = 0.3
    """Metres beyond the gate's line the robot's centre must get, after crossing the segment
    between the pair's estimated ground points, before the gate is done and the route turns
    to the goal (0: done on crossing, as before session 35). The estimate lies 0.1-0.3 m off
    the pair (ground points of boxes seen at an angle), and a robot that had crossed it by
    0.18 m, 0.08 m short of the real pair's line, turned back for the goal's route and never
    passed between them (outdoor 6 of dynanav85 offset 2)."""
    gap_unblock: str = "instructed"
    """Which judged gaps' M^P may reopen cells the current map blocks, in the MPC grid and the
    route memory (`build_cost_grid(unblock=)`, a named addition): "off" (M^P shapes the cost
    only, as before session 35), "instructed" (the instructed pass-between pair the answer
    names, `JudgeAnswer.through`) or "all" (every passable pair; not measured). Between a pair
    on grass (0.5, so M_in,cur = 0.385 (1 - M^C)) the two objects' M^C halos blocked the whole
    gap, and the route to the gate found no way (traced: outdoor 1 of dynanav85 offset 2 at
    grass 0.51). The veto's r_cur still reads M_score,cur without M^P (Eq. 7). With
    `gate_hold` and `gate_past`, on the 100 pass-between episodes of dynanav85 offsets 0-9
    (session 35): compliant 74 against 71, SR 90 against 89, none lost; with the unblock in
    the route memory only, 73 and 88."""
    gate_hold: float = 6.0
    """Seconds the last route found to the instructed pass-between gate stands in for a failed
    one (a named addition; 0: a failed route to the gate falls back on the goal at once, as
    before session 35). The ground between a pair is often a surface that composes near tau:
    grass at 0.5 is 0.385 in M_in,cur, so under the oracle's score noise one answer in three
    blocks all the grass in view, and the route memory keeps those cells blocked until the
    camera sees them again. With no way to the gate the route took the goal's at once and the
    robot drove off, never to see the gap under a kinder answer (traced: outdoor 1 of
    dynanav85 offsets 1 and 2, each after one answer scored grass 0.30 and 0.32). Held, the
    robot keeps heading for the gap (the MPC grid and the veto still read the current map)
    until a later answer unblocks it; a gate still unreachable after this long gives way to
    the goal as before. Following the held route alone, outdoor 1 of offset 2 still drove
    off: it led along the sidewalk while the current map blocked the grass, and the camera did
    not look back at the gap before the hold ended; `gate_look` faces the gap instead."""
    gate_look: bool = True
    """While the route to the instructed gate fails and `gate_hold` stands in for it, turn on
    the spot to face the gap's middle (within `gate_look_cone`) and hold there instead of
    following the held route (a named addition; False: follow it, as in session 35). The
    camera then sees the gap's ground again, so the route memory and the next answer can
    reopen it; the held route may lead along a sidewalk away from the gap. An unsafe rotation
    sweep falls back on the held route. Measured on the 100 pass-between episodes of
    dynanav85 offsets 0-9 (session 36, `scripts/eval.py --instruction=pass_between`, with
    `seek_probe`): compliant 81 against 80 without (outdoor 1 of offset 2 won: it faced the
    gap, the next answer reopened the grass and it passed between the stones; none lost), SR
    89 as without, with a collision 71 as without."""
    gate_look_cone: float = math.radians(25.0)
    """Radians off the camera's axis within which the gap's middle counts as faced."""
    margin_object_clear: float = 1.0
    """Metres round every detected object's ground point (current frame and pivot) where a
    blocked cell earns no `MPCConfig.semantic_margin`: the margin is for forbidden terrain,
    whose edge the controller grazed, not for object holes (with holes too it cost SR and
    keep-away compliance on dynanav85)."""
    seek_named: bool = True
    """Look for an instructed pass-between pair seen one member at a time (`JudgeAnswer.named`,
    a named addition; the pair straddles a way off the robot's shortest path, so one frame
    rarely holds both): members are remembered in the world frame and two of them make the
    gate; with one, the route goes toward it and, within `seek_look` metres, the robot turns
    once on the spot to look for its partner, then goes on (a partner seen later still makes
    the gate)."""
    seek_look: float = 3.5
    """Metres from the seen member within which the robot turns to look for the partner
    (members stand 1.3-1.7 m apart plus their own widths)."""
    seek_stand: float = 2.0
    """Metres short of the seen member the route aims at while it is farther than `seek_look`."""
    seek_probe: int = 1
    """Probes after a look-around that found no partner (`seek_named`; a named addition; 0:
    none). The partner stands 1.3-1.7 m plus both widths from the seen member, so it hides in
    the ring `probe_ring` round it; a rack or wall between the look-around's spot and the
    partner hides it from a turn on the spot. A probe routes to the ring's point on the bearing
    whose `probe_bins` arc (with its two neighbours) holds the most cells the route memory never
    observed, until the robot is within `probe_reach` of it or `probe_time` has passed; a
    partner seen on the way makes the gate. Fewer than `probe_min_cells` unseen: no probe.
    Measured on the 100 pass-between episodes of dynanav85 offsets 0-9 (session 36,
    `scripts/eval.py --instruction=pass_between`): compliant 80 against 74 without (warehouse
    14 of offsets 1 and 8, warehouse 1 of offset 7, warehouse 6 and 22 of offset 9, office 22
    of offset 6 won; none lost), SR 89 against 90 (warehouse 1 of offset 6 won; warehouse 14
    of offsets 3 and 8 lost), with a collision 71 against 72. The probe's point fell within
    0.4 m of the hidden partner in the traced warehouse episodes."""
    probe_ring: tuple[float, float] = (1.4, 3.0)
    """Metres (inner, outer) of the ring round the seen member where a probe looks."""
    probe_bins: int = 12
    """Bearing bins of the probe's ring."""
    probe_reach: float = 1.0
    """Metres from the probe's point at which the probe is done."""
    probe_time: float = 8.0
    """Seconds after which a probe that has not reached its point is given up. At 15 the same
    100 episodes gave compliant 80, SR 89, with a collision 72: warehouse 14 of offset 8 kept
    its success, warehouse 22 of offset 3 (its partner outside the outer wall,
    `docs/results/audit_suite_dynanav85.json`) ran out of time probing."""
    probe_min_cells: int = 6
    """Fewest never-observed ring cells (a bin and its two neighbours) worth a probe."""
    named_merge: float = 1.0
    """Metres: a member seen within this of a remembered one is the same object."""
    pair_foot_ratio: float = 0.0
    """A sighting of an instructed pass-between member makes the gate or joins the member
    memory only if its box's bottom-row depth is at least this fraction of the box's depth
    (`grounding.geometry.box_foot_ratio`; a named addition; 0: every sighting). A member whose
    foot hides behind a nearer object (a fence, a bench) gets a ground point on that object:
    traced on dynanav85 outdoor 1 of offset 3, such sightings put a member 2.4-3.2 m from the
    stone (ratios 0.26-0.54) and the robot spent 50 s at gates between wrong points; the
    sightings within 0.4 m of their object had 0.80-1.16. At 0.75 on the 100 pass-between
    episodes of offsets 0-9 (session 31, `scripts/eval.py --instruction=pass_between --set
    pair_foot_ratio=0.75`, scratch runs): SR 80 against 79, compliant 68 against 70 (outdoor 1
    of offset 3 won; warehouse 6 and 14 of offset 1, warehouse 14 of offset 6 lost: dropping a
    sighting, right or wrong, leaves the pair seen one member at a time); not adopted. The
    ground point's height above the floor (z of the lifted box bottom) is no test: a member
    whose top shows above a nearer desk lifts to 0.9 m with its (x, y) right (office 6 of
    offset 6)."""
    named_max_gap: float = 4.0
    """Metres: two remembered members farther apart than this are not one pair."""
    centre_holes: float = 0.5
    """Metres (0: off, the paper's hole at the box's ground point): centre each obstacle's M^C
    hole (not a person's, not a keep-away object's) on the object's estimated centre, its
    ground point plus min(hw, this) along the viewing ray (hw: the box's metric half-width, a
    square footprint assumed), with radius max(R, min(hw, this)) before the robot half-width
    (`_holes`; a named departure from Section III-A). Why: the ground point is the object's
    front contact, which moves round the object as the robot does, and the route memory keeps
    the union of every view's hole, so round an object wider than R the blocked ring reached
    ~1.0 m from its centre against the 0.65 m the robot needs, and 1.3-1.7 m gaps closed
    (traced on dynanav85 outdoor 1 of offset 8, session 31). The cap keeps a wide object (a
    rack, a fence) from a disc reaching far behind its front face; depth obstacles cover its
    ends. The cost: the hole now reaches max(R, hw) + half-width - hw past the front face
    (0.25-0.3 m) instead of R + half-width (0.5 m). Measured on all 850 episodes of dynanav85
    offsets 0-9 (session 32, `scripts/eval.py --method=mpc --set centre_holes=0.5` at da6103d,
    against the paper's holes, `docs/results/dynanav85_epyc*/mpc_session30.*`): SR 78.9
    against 75.6 (56 won, 28 lost: McNemar p = 0.003), compliance 91.6 against 92.2 (20 won,
    24 lost: p = 0.65; keep-away 144 of 150 against 149, each new one by <= 0.04 m),
    CR 66.9 against 67.6, clean SR 28.9 against 27.8; pass-between SR 89 of 100 against 79.
    Per offset, compliance >= 90 at 8 of the 10 offsets against 6 (offset 2 falls to 89.1
    from 92.2, offset 8 rises to 89.1 from 85.9). Adopted (session 32) on the ten offsets
    together; no offset was held out of this choice. Offset 10, run after it (`docs/results/
    dynanav85_epyc_offset10/`): SR / CR / compliance 83.5 / 75.3 / 89.1 against 81.2 / 70.6 /
    90.6 with the paper's holes."""
    centre_holes_scope: str = "all"
    """Which obstacles `centre_holes` moves: "all" plain obstacles, or "pair": only those of
    the classes a judge answer named as the instructed pass-between pair (`JudgeAnswer.
    pair_classes`, remembered over the episode), so nothing changes under any other
    instruction. Measured on the first 47 pass-between episodes of offsets 0-4 (session 32,
    `--instruction=pass_between --set centre_holes_scope=pair`, stopped there): SR 39 and
    compliant 37, against 39 / 35 with the paper's holes and 44 / 38 with "all": the gain
    comes from the other obstacles on the way, not the pair's members."""
    memory_in_grid: str = "off"
    """What of the route memory fills the MPC grid's unknown cells (beside and behind the
    camera's view, its blind strip; needs `route`; `select_memory`): "off"; "semantic", only
    the cells the map itself blocked (keep-away zones, obstacle holes, forbidden ground);
    "blocked", every remembered blocked cell; "near", the blocked cells within
    `memory_near_radius` of the robot; "clear", the blocked cells and the free ones remembered
    with score >= `memory_clear_score`; "all", every remembered cell, free and blocked;
    "stall", the "near" cells for `memory_stall_hold` Delta after the robot last stalled.
    Measured on an early draft of the suite (7094f5739af51aff), SR / compliance: "off" 61.2 /
    71.9, "semantic" 56.5 / 68.8, "all" 45.9 / 76.6. Measured again on the frozen dynanav85
    (offset 0, session 10, `--set memory_in_grid=...`), SR / CR / compliance and contacts with
    static obstacles, against "off" 69.4 / 71.8 / 90.6 and 39 contacts (in 8 episodes, mostly
    hospital door jambs beside the camera's view): "all" 68.2 / 67.1 / 87.5, 2; "blocked"
    67.1 / 68.2 / 85.9, 0; "near" 69.4 / 68.2 / 82.8, 2; "clear" 64.7 / 61.2 / 85.9, 3 (CR
    12 episodes better, 3 worse: McNemar p = 0.035; SR p = 0.34; at the held-out offset 1 it
    is 64.7 / 63.5 / 84.4 against 68.2 / 63.5 / 82.8, CR 9 better and 9 worse: the offset-0
    gain was chance among the 18 comparisons of this sweep). Every mode all but ends the
    contacts, but none gains SR and each loses compliance at offset 0 (no loss significant
    alone: `scripts/compare_runs.py`). "near" at the held-out offset 1: 65.9 / 60.0 / 89.1
    and 8 contacts against 68.2 / 63.5 / 82.8 and 28; over both offsets 67.6 / 64.1 / 85.9
    against 68.8 / 67.6 / 86.7. It stays off: no gain in SR, the target furthest from
    chance, and the contacts it ends touch 8 of 85 episodes at offset 0. "semantic" again at
    session 22's defaults (traced: the robot drove over a forbidden rug beside it after
    backing off from people): offset 0 68.2 / 72.9 / 92.2 against 72.9 / 77.6 / 84.4,
    offset 1 69.4 / 63.5 / 90.6 against 71.8 / 62.4 / 93.8 (SR 10 won, 16 lost over both).
    "near" again at session 49's defaults (session 53, offset 0,
    `docs/results/dynanav85_avx512/mpc_memory_near_session53.*`): 70.6 / 69.4 / 92.2 against
    82.4 / 69.4 / 92.2 (SR 3 won, 13 lost), the hospital's contacts with static bodies 25 -> 12:
    the remembered cells in the turn's sweep held robots still to the timeout (the planner now
    ignores them there, `planner._sweep_blocked_seen`), and cells remembered for people the
    detector missed left nothing feasible in crowded aisles. "stall" (session 53, offsets 0-9,
    `docs/results/dynanav85_avx512*/mpc_memory_stall.*`): SR 680 of 850 against 686 (11 won,
    17 lost), with a collision 553 against 555, compliant 597 of 640 against 602 (offset 7
    89.1), contacts with static bodies 106 against 135 (in 33 episodes against 35): it frees a
    robot wedged on a door jamb (hospital 17 of offset 0: 16 contacts to none), but it moves
    no target. Not the default."""
    memory_near_radius: float = 1.0
    """Metres: the reach of `memory_in_grid="near"` (and of "stall")."""
    memory_stall_hold: int = 10
    """Delta steps `memory_in_grid="stall"` keeps the "near" cells in the grid after the robot
    last stalled (a moving plan that did not move it: the base refused the motion, the robot
    touches something). "stall" is "near" only where it is needed: the strip beside the view
    holds what the robot touches (a door jamb), and "near" at all times also puts back cells
    the route memory holds for people the detector missed, so in a crowded aisle nothing was
    feasible (session 53: warehouse 12 of offset 0, `--set memory_in_grid=near`)."""
    memory_clear_score: float = 0.8
    """The least remembered score of a free cell `memory_in_grid="clear"` recalls."""
    people: TrackerConfig | None = field(default_factory=TrackerConfig)
    """Track detected people across Δ and let the MPC avoid their constant-velocity
    predictions (`recast_policy.runtime.people`, a named addition). None: people are only
    the current frame's static M^C holes."""
    traffic: TrafficConfig = field(default_factory=TrafficConfig)
    """The people-traffic memory's parameters (`recast_policy.runtime.people.TrafficMemory`, a
    named addition). The memory runs, and the MPC reads it, only with `mpc.w_traffic` > 0 and
    the tracker on."""
    track_every_step: bool = False
    """Update the person tracker on every control tick's frame (person detections only), not
    only at the Δ decisions (a named addition): a velocity from displacements 0.5 s apart,
    smoothed, lags a walking person by a second or more, and the guard acts between
    decisions. Off by default: alone it changed nothing measurable on the frozen dynanav85
    (offset 0, session 6's defaults: SR / CR / compliance 64.7 / 69.4 / 85.9 against 65.9 /
    68.2 / 85.9; 155
    collisions with people against 154) and costs a person detection every 0.1 s."""
    yield_track_every_step: bool = True
    """`track_every_step` while a yield instruction holds (a judge gave people a radius): the
    command-time speed cap toward the people yielded to (`yield_cap_always`) then sees someone
    who steps into the zone within 0.1 s instead of at the next decision (session 21)."""
    guard: GuardConfig | None = field(default_factory=GuardConfig)
    """The reactive people guard checked every control tick (`recast_policy.planning.guard`, a
    named addition): an escape command replaces the controller's when a tracked person would
    walk into the robot. Disabled by default (`GuardConfig.enabled`; measured there)."""
    route_hold: float = 0.0
    """Seconds a route stands in for a failed one (a named addition, off by default): when the
    route memory finds no way, the last route found is followed on, from the robot's position
    along its path (`RouteGuide.seen_from`), for up to this long; at 0 a failed route falls
    back on the straight line to the goal. A person the detector missed in a doorway is
    remembered as an obstacle and seals the room in the memory until the robot looks at the
    door again, and the straight line then leads into a wall (hospital 8 of dynanav85: no
    route from 11 s on, 66 % of the decisions). Measured at 10 s on dynanav85 offset 0
    (session 14, AMD EPYC): SR / CR / compliance 68.2 / 75.3 / 89.1 against 68.2 / 74.1 /
    92.2, no success changed (hospital 8 left its room and still ran out of time); not
    adopted, like `RouteConfig.stale_after`, which removes the same outages another way."""
    carry_preferences: bool = True
    """Multiply the pivot's heading and gap preferences (BEV(M^H) BEV(M^P)) onto the MPC grid
    inside the current view too (DESIGN.md's grid alone keeps them only where the current
    camera does not look, so the instruction's heading and gap guidance would be lost). Only
    the current map's cells get the factor: the carried pivot map's cells hold it already."""

    def __post_init__(self) -> None:
        if self.first_wait_turn_deg is not None and not 0.0 < self.first_wait_turn_deg < 180.0:
            raise ValueError(
                f"first_wait_turn_deg must be None or in (0, 180), got {self.first_wait_turn_deg}"
            )
        if self.memory_in_grid not in ("off", "semantic", "blocked", "near", "clear", "all", "stall"):
            raise ValueError(
                "memory_in_grid must be 'off', 'semantic', 'blocked', 'near', 'clear', 'all' or "
                f"'stall', got {self.memory_in_grid!r}"
            )
        if self.memory_stall_hold < 1:
            raise ValueError(f"memory_stall_hold must be >= 1 Delta, got {self.memory_stall_hold}")
        if not (self.memory_near_radius >= 0 and 0.0 <= self.memory_clear_score <= 1.0):
            raise ValueError(
                "memory_near_radius must be >= 0 and memory_clear_score in [0, 1], got "
                f"{self.memory_near_radius}, {self.memory_clear_score}"
            )
        if not 0.0 <= self.turn_pace < 2.0 * math.pi or not 0.0 <= self.turn_pace_wait < math.inf:
            raise ValueError(
                f"turn_pace must be in [0, 2 pi) rad and turn_pace_wait a finite number of seconds "
                f">= 0, got {self.turn_pace}, {self.turn_pace_wait}"
            )
        if 0.0 < self.turn_pace <= self.mpc.rotate_speed * self.mpc.delta:
            raise ValueError(
                f"turn_pace {self.turn_pace} rad is within one decision's rotation "
                f"({self.mpc.rotate_speed * self.mpc.delta} rad): the turn could never go on"
            )
        if not 0.0 <= self.seek_stand < self.seek_look:
            raise ValueError(
                f"seek_stand must be in [0, seek_look), got {self.seek_stand} (seek_look {self.seek_look})"
            )
        if not 0.0 < self.gate_look_cone < math.pi:
            raise ValueError(f"gate_look_cone must be in (0, pi) radians, got {self.gate_look_cone}")
        if self.seek_probe < 0:
            raise ValueError(f"seek_probe must be >= 0 (0: no probe), got {self.seek_probe}")
        if not 0.0 <= self.probe_ring[0] < self.probe_ring[1]:
            raise ValueError(
                f"probe_ring must be (inner, outer) with 0 <= inner < outer, got {self.probe_ring}"
            )
        if self.probe_bins < 3:
            raise ValueError(f"probe_bins must be at least 3, got {self.probe_bins}")
        if self.probe_reach <= 0.0 or self.probe_time <= 0.0 or self.probe_min_cells < 1:
            raise ValueError(
                "probe_reach and probe_time must be > 0 and probe_min_cells >= 1, got "
                f"{self.probe_reach}, {self.probe_time}, {self.probe_min_cells}"
            )
        if not 0.0 <= self.pair_foot_ratio <= 1.0:
            raise ValueError(
                f"pair_foot_ratio must be in [0, 1] (0: every sighting), got {self.pair_foot_ratio}"
            )
        if self.centre_holes_scope not in ("all", "pair"):
            raise ValueError(f"centre_holes_scope must be 'all' or 'pair', got {self.centre_holes_scope!r}")
        if not (math.isfinite(self.centre_holes) and self.centre_holes >= 0.0):
            raise ValueError(
                f"centre_holes must be a finite distance >= 0 m (0: off), got {self.centre_holes}"
            )
        if not 0.0 < self.named_merge < self.named_max_gap:
            raise ValueError(
                f"named_merge must be in (0, named_max_gap), got {self.named_merge} "
                f"(named_max_gap {self.named_max_gap})"
            )
        if not (math.isfinite(self.person_slow_factor) and 0.0 <= self.person_slow_factor <= 1.0):
            raise ValueError(f"person_slow_factor must be in [0, 1], got {self.person_slow_factor}")
        if self.person_point not in ("bottom", "surface"):
            raise ValueError(f"person_point must be 'bottom' or 'surface', got {self.person_point!r}")
        if not (math.isfinite(self.person_depth) and 0.0 <= self.person_depth <= 1.0):
            raise ValueError(f"person_depth must be in [0, 1] m, got {self.person_depth}")
        if not 0.0 < self.unnamed_mass <= 1.0:
            raise ValueError(f"unnamed_mass must be in (0, 1], got {self.unnamed_mass}")
        if self.unnamed_ground not in UNNAMED_GROUND:
            raise ValueError(f"unnamed_ground must be one of {UNNAMED_GROUND}, got {self.unnamed_ground!r}")
        if not (math.isfinite(self.keep_away_shadow) and 0.0 <= self.keep_away_shadow <= 3.0):
            raise ValueError(f"keep_away_shadow must be in [0, 3] m, got {self.keep_away_shadow}")
        if self.gap_unblock not in ("off", "instructed", "all"):
            raise ValueError(f"gap_unblock must be 'off', 'instructed' or 'all', got {self.gap_unblock!r}")
        if not (math.isfinite(self.gate_past) and self.gate_past >= 0.0):
            raise ValueError(f"gate_past must be a finite number of metres >= 0, got {self.gate_past}")
        if not (math.isfinite(self.gate_min_width) and self.gate_min_width >= 0.0):
            raise ValueError(f"gate_min_width must be finite metres >= 0, got {self.gate_min_width}")
        if not (math.isfinite(self.gate_approach) and self.gate_approach >= 0.0):
            raise ValueError(f"gate_approach must be finite metres >= 0, got {self.gate_approach}")
        if not (math.isfinite(self.gate_hold) and self.gate_hold >= 0.0):
            raise ValueError(f"gate_hold must be a finite number of seconds >= 0, got {self.gate_hold}")
        if not (math.isfinite(self.route_hold) and self.route_hold >= 0.0):
            raise ValueError(f"route_hold must be a finite number of seconds >= 0, got {self.route_hold}")
        turn = self.yield_blind_turn
        if not (self.yield_blind_speed >= 0.0 and math.isfinite(turn) and turn >= 0.0):
            raise ValueError(
                "yield_blind_speed must be >= 0 m/s (inf: no cap) and yield_blind_turn a finite rate "
                f">= 0 rad/s, got {self.yield_blind_speed}, {self.yield_blind_turn}"
            )
        if not (math.isfinite(self.yield_creep) and self.yield_creep >= 0.0):
            raise ValueError(f"yield_creep must be a finite speed >= 0 m/s, got {self.yield_creep}")
        if self.ground_memory_s is not None and not (
            math.isfinite(self.ground_memory_s) and self.ground_memory_s > 0.0
        ):
            raise ValueError(
                f"ground_memory_s must be None or a finite number of seconds > 0, got {self.ground_memory_s}"
            )
        if not (0.0 <= self.ground_memory_score <= 1.0 and 0.0 < self.ground_memory_mass <= 1.0):
            raise ValueError(
                "ground_memory_score must be in [0, 1] and ground_memory_mass in (0, 1], got "
                f"{self.ground_memory_score}, {self.ground_memory_mass}"
            )
        if not (math.isfinite(self.ground_memory_hold) and self.ground_memory_hold >= 0.0):
            raise ValueError(
                f"ground_memory_hold must be a finite distance >= 0 m, got {self.ground_memory_hold}"
            )
        if not (math.isfinite(self.forbidden_margin) and self.forbidden_margin >= 0.0):
            raise ValueError(
                f"forbidden_margin must be a finite distance >= 0 m, got {self.forbidden_margin}"
            )
        if self.forbidden_margin > 0 and self.ground_memory_s is None:
            raise ValueError(
                "forbidden_margin needs the ground memory: set ground_memory_s (it is None), or "
                "forbidden_margin=0"
            )
        if not (math.isfinite(self.escape_people) and self.escape_people >= 0.0):
            raise ValueError(f"escape_people must be a finite distance >= 0 m, got {self.escape_people}")
        if self.escape_people > 0 and self.mpc.escape_slack is None:
            raise ValueError("escape_people needs the escape rule: set mpc.escape_slack (it is None)")
        if self.soft_people and not self.soft_people_yield and not self.standing_verdicts:
            raise ValueError(
                "soft_people with soft_people_yield off needs standing_verdicts: only they record "
                "that a yield gave people a radius (or set soft_people=False)"
            )
        if not (math.isfinite(self.soft_people_pad) and 0.0 <= self.soft_people_pad <= 1.0):
            raise ValueError(f"soft_people_pad must be a fraction in [0, 1], got {self.soft_people_pad}")
        if not (math.isfinite(self.soft_people_radius) and self.soft_people_radius > 0.0):
            raise ValueError(
                f"soft_people_radius must be a finite distance > 0 m, got {self.soft_people_radius}"
            )
        if self.yield_hole_radius is not None and not (
            math.isfinite(self.yield_hole_radius) and self.yield_hole_radius >= 0.0
        ):
            raise ValueError(
                f"yield_hole_radius must be None or a finite radius >= 0 m, got {self.yield_hole_radius}"
            )


@dataclass(frozen=True)
class PivotMaps:
    """The cached maps of the current pivot."""

    delta_index: int
    pose: np.ndarray
    labels: list[str]
    label_scores: torch.Tensor
    detections: tuple[Detection, ...]
    scores: np.ndarray
    obstacle: np.ndarray
    radius: np.ndarray
    maps: FrameMaps
    obstacles: torch.Tensor
    preference: torch.Tensor
    """(1, nx, ny) BEV(M^H) * BEV(M^P) of the pivot (1 outside its coverage)."""
    hidden: torch.Tensor | None = None
    """(nx, ny) bool cells whose map value is a person's body (`planning.grid.person_cells`),
    which leave the pivot's coverage in the MPC grid; None without `soft_people`."""
    unblock: torch.Tensor | None = None
    """(1, nx, ny) BEV(M^P) of the pairs whose corridors may reopen blocked cells
    (`NavigatorConfig.gap_unblock`), pivot body frame; None: no such pair."""


@dataclass
class StepRecord:
    """Diagnostics of the last decision (for videos, logs and the control-step benchmark)."""

    step: int = 0
    tick: TickState | None = None
    current: FrameMaps | None = None
    plan: Plan | None = None
    route: RouteGuide | None = None
    grid: CostGrid | None = None
    traffic: np.ndarray | None = None
    """(nx, ny) people traffic on the BEV grid the MPC read (`NavigatorConfig.traffic`)."""
    timings_ms: dict[str, float] = field(default_factory=dict)


def _check_clocks(cfg: NavigatorConfig, scheduler: JudgeScheduler) -> None:
    """The control period and the Δ grid, configured in the navigator, the planner and the
    scheduler, must agree: lag, pivot age and the controller's rate limit all count them."""
    spd = scheduler.config.steps_per_delta
    if spd != cfg.steps_per_delta:
        raise ValueError(
            f"the scheduler counts {spd} env steps per Delta, "
            f"NavigatorConfig.steps_per_delta {cfg.steps_per_delta}"
        )
    if not math.isclose(cfg.env_dt, cfg.mpc.control_dt, rel_tol=1e-9):
        raise ValueError(
            f"NavigatorConfig.env_dt {cfg.env_dt} s must equal MPCConfig.control_dt {cfg.mpc.control_dt} s"
        )
    if not math.isclose(cfg.steps_per_delta * cfg.env_dt, cfg.mpc.delta, rel_tol=1e-9):
        raise ValueError(
            f"steps_per_delta {cfg.steps_per_delta} x env_dt {cfg.env_dt} s must equal "
            f"MPCConfig.delta {cfg.mpc.delta} s"
        )


class RecastMPCNavigator:
    """Judge -> AC map on pivot and current frames -> MPC -> controller, on any frame source."""

    def __init__(
        self,
        scheduler: JudgeScheduler,
        segmenter: Segmenter,
        detector: Detector,
        config: NavigatorConfig | None = None,
    ) -> None:
        self.cfg = config or NavigatorConfig()
        _check_clocks(self.cfg, scheduler)
        self.scheduler = scheduler
        self.segmenter = segmenter
        self.detector = detector
        self.planner = TrainingFreePlanner(self.cfg.mpc, self.cfg.acmap)
        self.controller = WaypointController(self.cfg.mpc)
        self.watchdog = Watchdog.from_config(self.cfg.mpc)
        route = self.cfg.route
        self.memory = RouteMemory(route, self.cfg.acmap.bev) if route is not None and route.enabled else None
        self.tracker = PersonTracker(self.cfg.people) if self.cfg.people is not None else None
        on = self.tracker is not None and self.cfg.mpc.w_traffic > 0
        self.traffic = TrafficMemory(self.cfg.traffic) if on else None
        gm = self.cfg.ground_memory_s
        self.ground_memory = (
            GroundMemory(self.cfg.acmap.bev, max_age=gm, hold_radius=self.cfg.ground_memory_hold)
            if gm is not None
            else None
        )
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode (clears the pivot, the plan and the scheduler)."""
        self.scheduler.reset(seed)
        self.planner.reset(seed)
        if self.memory is not None:
            self.memory.reset()
        if self.tracker is not None:
            self.tracker.reset()
        if self.traffic is not None:
            self.traffic.reset()
        if self.ground_memory is not None:
            self.ground_memory.reset()
        self._people: np.ndarray = np.zeros((0, 2))
        self._people_ground: np.ndarray = np.zeros((0, 2))
        self._detections: list[Detection] = []
        self._stall = 0
        self._memory_hold = 0  # Delta steps left of `memory_in_grid="stall"`'s near cells
        self._decide_pose: np.ndarray | None = None
        self._gate: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # (a, b, normal) world
        self._gate_done = False
        self._last_route: tuple[RouteGuide, float] | None = None
        """(the last route the memory found, its time in s) for `NavigatorConfig.route_hold`."""
        self._gate_route: tuple[RouteGuide, float] | None = None
        """(the last route found to the gate now set, its time in s) for `NavigatorConfig.gate_hold`."""
        self._gate_prev: np.ndarray | None = None
        self._gate_cross: np.ndarray | None = None
        """The gate's normal as the robot crossed its segment, until it is `gate_past` beyond."""
        self._named: list[tuple[np.ndarray, int]] = []
        """(world ground point, times seen) of instructed pass-between members (`seek_named`)."""
        self._seek: np.ndarray | None = None
        """The remembered member the robot goes to look beside (`seek_named`), or None."""
        self._seek_turn: float | None = None
        """Radians of the look-around turn so far (None: not started; inf: done)."""
        self._seek_yaw = 0.0
        self._seek_dir = 1
        self._probe: tuple[np.ndarray, float] | None = None
        """(world point, start time in s) of the probe under way (`seek_probe`), or None."""
        self._probes_left = self.cfg.seek_probe
        self._gate_held = False
        """This decision's route to the gate failed and the held one stands in (`gate_look`)."""
        self._paced_for = -1
        self._paced_wait = 0.0
        """The step of the asked frame a paced turn last held for, and the seconds it held
        (`turn_pace_wait`)."""
        self._surface_scores: dict[str, list[float]] = {}
        """label -> every surface score the episode's answers gave it (`pool_surfaces`)."""
        self._surface_memory: dict[str, tuple[str, float]] = {}
        """normalised label -> (label, score) of the newest answer naming it (`surface_memory`)."""
        self._named_mass = torch.zeros(0)
        """(1, H, W) the current frame's P_c summed over the pivot's categories (`unnamed_ground`)."""
        self._forbidden_mass = torch.zeros(0)
        """(1, H, W) the same over the surfaces the judge forbids (`ground_memory_score`)."""
        self._pooled_query: int | None = None
        self._pooled_answer: JudgeAnswer | None = None
        self._standing: dict[str, tuple[float, float]] = {}
        """label -> (score, radius) of objects a judge answer gave a keep-away radius."""
        self._survey: float | None = None
        """Radians turned by the survey so far (None: not started; inf: done or skipped)."""
        self._pair_wanted = False
        """An answer said the instruction names a pass-between pair (`JudgeAnswer.pair_classes`)."""
        self._pair_labels: set[str] = set()
        """Classes judge answers named as the instructed pass-between pair (`centre_holes_scope`)."""
        self._survey_yaw = 0.0
        self._yield_radius = 0.0
        """The largest radius a judge answer gave a person (a yield instruction), 0 if none."""
        self._zones: list[tuple[str, np.ndarray, float]] = []
        """(label, world ground point, hole core radius) of keep-away objects seen so far."""
        self._zone_points: list[np.ndarray] = []
        """World surface points (M, 2) of each zone (`keep_away_surface`; empty otherwise)."""
        self.pivot: PivotMaps | None = None
        self.plan: Plan | None = None
        self.plan_pose: np.ndarray | None = None
        self.plan_time = 0.0
        self.speed_scale = 0.0
        self.v_prev = 0.0
        self.w_prev = 0.0
        self.person_scale = 1.0
        self._yield_hold = False
        """A yield caps this Δ's speed toward the people held for (`NavigatorConfig.yield_creep`)."""
        self._odom: tuple[int, np.ndarray] | None = None
        self._guard_grid: tuple | None = None
        """(grid, tracked people body frame, world pose, blocked cells or None) of the last decision."""
        self.guard_result: GuardResult | None = None
        self.record = StepRecord()
        self._last_step: int | None = None
        self._same_step = 0
        """Consecutive calls with the last frame's step (a step that never advances is logged)."""
        self._last_fault: str | None = None

    # -- per env step -----------------------------------------------------------------
    def act(self, frame: Frame, now: float | None = None, odom_time: float | None = None) -> np.ndarray:
        """The (v, w) command for this env step.

        Args:
            frame: the newest frame (its `step` drives the Δ grid).
            now: the current time in seconds (default: the frame's own time, as in the
                simulator, where frames are never stale); the watchdog stops the robot when
                the frame or its odometry is older than its limits.
            odom_time: when `frame.pose` was measured, in seconds on `now`'s clock (default:
                the frame's own time, as in the simulator).

        An unusable frame (a non-finite pose or goal, or a step before the last frame's) gets
        a stop (`PlanStatus.STOP_BAD_INPUT`, logged), not an exception, and leaves the
        navigator's state as it was.

        Runs under `torch.inference_mode()` (nothing of the loop is differentiated; it saves
        the autograd bookkeeping of every tensor op, about 2 ms per decision on one thread), so
        the tensors it keeps (`record`, `pivot`, the planner's warm start) are inference
        tensors: read them freely, clone them before an in-place change outside this mode.
        """
        with torch.inference_mode():
            return self._act(frame, now, odom_time)

    def _frame_fault(self, frame: Frame) -> str | None:
        """Why `frame` cannot be used, or None: a pose or goal that is not finite, or a step
        before the last frame's (a late frame would move the Delta grid back)."""
        pose, goal = np.asarray(frame.pose, float), np.asarray(frame.goal, float)
        if pose.shape != (3,) or not np.isfinite(pose).all():
            return f"pose must be 3 finite numbers (x, y, yaw), got {pose.tolist()}"
        if goal.shape != (2,) or not np.isfinite(goal).all():
            return f"goal must be 2 finite numbers (body frame), got {goal.tolist()}"
        if self._last_step is not None and frame.step < self._last_step:
            return f"frame step {frame.step} is before the last frame's {self._last_step} (a late frame)"
        return None

    def _stop_bad_input(self, fault: str) -> np.ndarray:
        """STOP_BAD_INPUT for an unusable frame: nothing of it enters the odometry, the
        scheduler, the maps or the memories; the next good frame carries on from the last."""
        if fault != self._last_fault:
            log.warning("unusable frame, stopping: %s", fault)
        self._last_fault = fault
        self.plan = Plan.stopped(PlanStatus.STOP_BAD_INPUT, self.cfg.mpc.horizon, fault)
        self.speed_scale = 0.0
        return np.zeros(2, dtype=np.float32)

    def _act(self, frame: Frame, now: float | None, odom_time: float | None) -> np.ndarray:
        t_frame = frame.step * self.cfg.env_dt
        now = t_frame if now is None else float(now)
        fault = self._frame_fault(frame)
        if fault is not None:
            return self._stop_bad_input(fault)
        check = self.watchdog.check(now, t_frame, t_frame if odom_time is None else float(odom_time))
        if not check.ok:
            log.warning("watchdog: %s", check.message)
            self.plan = Plan.stopped(check.status, self.cfg.mpc.horizon, check.message)
            self.plan_pose, self.plan_time = np.asarray(frame.pose, float), now
            return self._command(frame, now, guard=False)
        if frame.step == self._last_step:
            self._same_step += 1
            if self._same_step == 2 * self.cfg.steps_per_delta:
                log.warning(
                    "frame.step has stayed %d for %d calls: the navigator decides once per Delta of "
                    "frame.step, so it will not plan again until the step advances",
                    frame.step,
                    self._same_step + 1,
                )
        else:
            self._same_step = 0
        self._measure_velocity(frame)
        first = self._last_step is None
        if first or frame.step // self.cfg.steps_per_delta != self._last_step // self.cfg.steps_per_delta:
            self._decide(frame, now)
        elif self.tracker is not None and (
            self.cfg.track_every_step or (self.cfg.yield_track_every_step and self._yield_radius > 0)
        ):
            self._track(frame)
        self._last_step = frame.step
        return self._command(frame, now)

    def _track(self, frame: Frame) -> None:
        """Between decisions: this frame's person detections into the tracker."""
        pts = self._person_points(self.detector.detect(frame, ["person"]), frame)
        centres = person_centres(pts, self.cfg.acmap.camera.mount_x, self.cfg.person_depth)
        world = body_to_world(np.asarray(frame.pose, float), centres)
        self.tracker.update(world, frame.step * self.cfg.env_dt, view=self._camera_view(frame))

    def _person_points(self, detections: Sequence[Detection], frame: Frame) -> np.ndarray:
        """(P, 2) body-frame points of the people `detections` (those with a ground point), as
        `person_point` measures them: their ground points, or the nearest surface of their
        boxes' torso band."""
        ppl = [d for d in detections if d.ground_xy is not None]
        if self.cfg.person_point == "bottom" or not ppl or frame.depth is None:
            return np.array([d.ground_xy for d in ppl], float).reshape(-1, 2)
        depth = np.asarray(frame.depth)
        cam = camera_for_frame(None, frame.sim, *depth.shape)  # as the detector's ground points
        xy, ok = box_surface_points(np.array([d.box for d in ppl], float), depth, cam)
        return np.where(ok[:, None], xy, np.array([d.ground_xy for d in ppl], float))

    def _camera_view(self, frame: Frame) -> tuple[np.ndarray, float]:
        """The camera's world pose and half field of view (`PersonTracker.update(view=)`)."""
        cam = self.cfg.acmap.camera
        pose = np.asarray(frame.pose, float)
        xy = body_to_world(pose, np.array([[cam.mount_x, 0.0]]))[0]
        return np.array([xy[0], xy[1], pose[2]]), math.radians(cam.hfov_deg) / 2.0

    def _measure_velocity(self, frame: Frame) -> None:
        """The base's (v, w) over the last env step, from two odometry poses (a named addition:
        the paper does not say what the tracker starts from). The controller's rate limit and
        the MPC's rollouts start from it, not from the last command: when the base is blocked
        (in contact) the two differ, and a reverse ramped from the refused forward command
        drove the robot forward again (traced in hospital 10 of dynanav85: wedged in a door
        frame, each back-off between 24 and 30 s moved it 3-6 cm forward). Measured on
        dynanav85 it cost SR all the same (offset 0: 57.6 against 63.5 with the last command,
        8 episodes lost, 5 of them in the hospital, and 3 won; offset 1: 57.6 against 63.5):
        the traces suggest (no measurement isolates it) that pushing on with the refused
        command, and its larger pure-pursuit yaw rate, wriggled the robot through door frames.
        A correct base model comes first; the door problem stays open."""
        pose = np.asarray(frame.pose, float)
        prev = self._odom
        self._odom = (frame.step, pose.copy())
        if prev is None or frame.step <= prev[0]:
            return
        dt = (frame.step - prev[0]) * self.cfg.env_dt
        dyaw = math.remainder(float(pose[2] - prev[1][2]), 2.0 * math.pi)
        mid = float(prev[1][2]) + 0.5 * dyaw
        d = pose[:2] - prev[1][:2]
        self.v_prev = float(d[0] * math.cos(mid) + d[1] * math.sin(mid)) / dt
        self.w_prev = dyaw / dt

    def _command(self, frame: Frame, now: float, guard: bool = True) -> np.ndarray:
        if self.plan is None or self.plan_pose is None or self.speed_scale <= 0.0:
            v, w = 0.0, 0.0
        else:
            rel = se2_relative(
                torch.as_tensor(self.plan_pose, dtype=torch.float64),
                torch.as_tensor(np.asarray(frame.pose, float), dtype=torch.float64),
            ).float()
            v, w = self.controller.command(
                self.plan,
                rel,
                now - self.plan_time,
                self.v_prev,
                self.w_prev,
                speed_scale=self.speed_scale * self.person_scale,
            )
            capped = self._yield_hold or (
                self.cfg.yield_cap_always and self.cfg.yield_in_mpc and self._yield_radius > 0
            )
            if capped and v > 0.0:
                v = min(v, self._yield_cap(frame))
            if self._yield_radius > 0 and abs(w) > self.cfg.yield_blind_turn:
                v = min(v, self.cfg.yield_blind_speed)
        self.guard_result = None
        if (
            guard
            and self.cfg.guard is not None
            and self.cfg.guard.enabled
            and self.tracker is not None
            and self.tracker.tracks
            and self._guard_grid is not None  # no static knowledge yet: no escapes
        ):
            v, w = self._guard(frame, float(v), float(w))
        self.v_prev, self.w_prev = float(v), float(w)
        return np.array([v, w], np.float32)

    def _yield_cap(self, frame: Frame) -> float:
        """Highest forward speed (m/s) that moves the robot toward no held-for person faster
        than `yield_creep`: the tracks carried to this command's pose and time."""
        cfg = self.cfg
        if self.tracker is None:
            return cfg.yield_creep
        pose = np.asarray(frame.pose, float)
        p = torch.as_tensor(self.tracker.state_body(pose, frame.step * cfg.env_dt), dtype=torch.float32)
        p = p.reshape(-1, 4)
        dist = torch.linalg.norm(p[:, :2], dim=-1)
        cos_b = p[:, 0] / dist.clamp_min(1e-6)
        away = (p[:, :2] * p[:, 2:]).sum(-1) / dist.clamp_min(1e-6) > cfg.yield_away_speed
        held = (dist < self._yield_radius + cfg.yield_margin) & ~away
        held &= cos_b > max(math.cos(math.radians(cfg.yield_cone_deg)), 1e-3)
        if not bool(held.any()):
            return math.inf
        return float((cfg.yield_creep / cos_b[held]).min())

    def _guard(self, frame: Frame, v: float, w: float) -> tuple[float, float]:
        """The reactive people guard on the command about to be sent (`guard_command`)."""
        gcfg, mpc = self.cfg.guard, self.cfg.mpc
        pose = np.asarray(frame.pose, float)
        people = self.tracker.state_body(pose, frame.step * self.cfg.env_dt)
        rel = None
        if self._guard_grid is not None:
            grid_pose = self._guard_grid[2]
            rel = se2_relative(
                torch.as_tensor(grid_pose, dtype=torch.float64), torch.as_tensor(pose, dtype=torch.float64)
            ).numpy()
        bev = self.cfg.acmap.bev
        v_hi = mpc.v_max
        if self._yield_radius > 0 and _yielding(
            torch.as_tensor(people, dtype=torch.float32), self._yield_radius + self.cfg.yield_margin, self.cfg
        ):
            v_hi = 0.1  # a yield instruction: no escape toward the person the robot gives way to
        res = guard_command(
            (v, w),
            self.v_prev,
            self.w_prev,
            people,
            gcfg,
            dt=self.cfg.env_dt,
            a_max=mpc.a_max,
            alpha_max=mpc.alpha_max,
            v_limits=(min(min(gcfg.speeds), 0.0), v_hi),
            w_max=mpc.w_max,
            offsets=tuple(mpc.footprint_offsets),
            footprint_radius=mpc.footprint_radius,
            person_radius=mpc.person_radius,
            blocked=self._guard_blocked,
            pose_grid_cur=rel,
            grid_origin=(bev.x_min, bev.y_min),
            resolution=bev.resolution,
        )
        self.guard_result = res
        if res.intervened:
            log.debug(
                "guard: (%.2f, %.2f) -> (%.2f, %.2f), J %.3f -> %.3f",
                v,
                w,
                res.v,
                res.w,
                res.intrusion_nominal,
                res.intrusion,
            )
        return res.v, res.w

    def _remember_guard_grid(self, grid: CostGrid, people: torch.Tensor | None, pose: np.ndarray) -> None:
        """Keep what the guard's static test needs from this decision (built lazily by
        `_guard_blocked`, only when an escape is looked for)."""
        if self.cfg.guard is None or not self.cfg.guard.enabled:
            return
        self._guard_grid = (grid, None if people is None else people.numpy().copy(), pose.copy(), None)

    def _guard_blocked(self) -> np.ndarray:
        """(nx, ny) cells the guard's escapes must not put a footprint disc on, body frame of the
        last decision: the MPC grid's blocked cells and those costing at least
        `guard.cost_block` (forbidden terrain, keep-away skirts), plus the cells the route
        memory holds blocked (beside and behind the robot the camera sees nothing), minus the
        tracked people's own holes."""
        grid, people, pose, cached = self._guard_grid
        if cached is not None:
            return cached
        gcfg = self.cfg.guard
        blocked = grid.blocked[0].numpy() | (grid.cell_cost(0.0)[0].numpy() >= gcfg.cost_block)
        if self.memory is not None:
            state, _ = self.memory.body_layers(pose)
            blocked = blocked | (state.numpy() == BLOCKED)
        if people is not None and len(people):
            cells = bev_cell_centres(self.cfg.acmap.bev).numpy()
            for p in people:
                blocked &= np.hypot(cells[..., 0] - p[0], cells[..., 1] - p[1]) > gcfg.person_clear
        self._guard_grid = (grid, people, pose, blocked)
        return blocked

    def _decide(self, frame: Frame, now: float) -> None:
        cfg = self.cfg
        times: dict[str, float] = {}
        t0 = time.perf_counter()
        pose_now = np.asarray(frame.pose, float)
        # A Δ the navigator itself held the robot (a yield's GO, a stale pivot) is no stall.
        held = self.speed_scale <= 0.0 or (
            (self.person_scale <= 0.0 or self._yield_hold)
            and self.plan is not None
            and self.plan.status == PlanStatus.GO
        )
        if self.plan is not None and self.plan.status.moves and self._decide_pose is not None and not held:
            d = pose_now - self._decide_pose
            turned = abs(math.remainder(float(d[2]), 2.0 * math.pi))
            self._stall = 0 if (math.hypot(d[0], d[1]) > 0.02 or turned > 0.03) else self._stall + 1
        else:
            self._stall = 0
        self._memory_hold = cfg.memory_stall_hold if self._stall > 0 else max(self._memory_hold - 1, 0)
        self._decide_pose = pose_now
        labels = self.scheduler.guide.detector_labels()
        tick = self.scheduler.tick(frame, lambda f: self.detector.detect(f, labels))
        times["scheduler"] = _ms(t0)
        self.record = StepRecord(step=frame.step, tick=tick, timings_ms=times)
        self.speed_scale = tick.speed_scale
        if tick.pivot is None:
            turn = self._first_wait_turn(frame)
            if turn is not None:
                self.speed_scale = 1.0  # no pivot holds a turn on the spot still (its v is 0)
            self.plan = turn or Plan.stopped(
                PlanStatus.STOP_UNVERIFIED, cfg.mpc.horizon, "waiting for the first answer"
            )
            self.plan_pose, self.plan_time = np.asarray(frame.pose, float), now
            self.record.plan = self.plan
            return
        if tick.new_pivot or self.pivot is None:
            t = time.perf_counter()
            self.pivot = self._pivot_maps(tick)
            self._update_gate(tick, pose_now)
            times["pivot_maps"] = _ms(t)
        self._check_gate(pose_now)
        pv = self.pivot
        t = time.perf_counter()
        cur = self._current_maps(frame, pv)
        times["current_maps"] = _ms(t)
        t = time.perf_counter()
        pose_pv_cur = se2_relative(
            torch.as_tensor(pv.pose, dtype=torch.float64),
            torch.as_tensor(np.asarray(frame.pose, float), dtype=torch.float64),
        ).float()[None]
        depth = torch.from_numpy(np.nan_to_num(np.asarray(frame.depth, np.float32), nan=0.0))[None]
        lifted = lift_depth_strided(depth, cfg.acmap, cfg.mpc)  # for the obstacles and the route's ground
        mine, hidden = self._soft_people_layers(self._detections, lifted)
        obstacles = depth_obstacles(depth, cfg.acmap, cfg.mpc, lifted=lifted, exclude=mine)
        ground = depth_ground(depth, cfg.acmap, cfg.mpc, lifted=lifted)[0]
        coverage = cur.coverage
        named = None
        if cfg.unnamed_ground != "blocked" or self.ground_memory is not None:
            named, _ = rasterize_ground(self._named_mass, cfg.acmap.camera, cfg.acmap.bev)
        if cfg.unnamed_ground != "blocked":
            unnamed = ground & (named[0] < cfg.unnamed_mass)  # outside the coverage, named is 0
            ground = ground & ~unnamed
            if cfg.unnamed_ground == "unknown":
                coverage = coverage & ~unnamed
        if hidden is not None:  # `soft_people`: the ground a person hides is the pivot's or unknown
            coverage = coverage & ~hidden
        coverage_pv = pv.maps.coverage if pv.hidden is None else pv.maps.coverage & ~pv.hidden
        unblock = None
        if pv.unblock is not None:  # carried as (boost - 1): off the pivot's grid reads 1
            unblock = transport_grid((pv.unblock - 1.0)[:, None], pose_pv_cur, cfg.acmap.bev)[:, 0] + 1.0
        grid = build_cost_grid(
            cur.score,
            coverage,
            cfg.acmap,
            cfg.mpc,
            score_pv=pv.maps.score,
            coverage_pv=coverage_pv,
            pose_pv_cur=pose_pv_cur,
            obstacles_cur=obstacles,
            obstacles_pv=pv.obstacles,
            preference_pv=pv.preference if cfg.carry_preferences else None,
            margin_exclude=self._near_objects(pv, pose_now) if cfg.mpc.semantic_margin > 0 else None,
            unblock=unblock,
        )
        if self.ground_memory is not None and named is not None:
            grid = self._ground_memory(grid, cur, named[0], obstacles[0], pose_now, now)
        if cfg.keep_away_memory and self._zones:
            offsets = torch.tensor([[o, 0.0] for o in cfg.mpc.footprint_offsets])
            grid = with_zones(grid, *self._zones_body(pose_now), footprint=offsets)
        times["grid"] = _ms(t)
        self.record.grid = grid
        goal = torch.as_tensor(np.asarray(frame.goal, np.float32))
        route = None
        if self.memory is not None:
            t = time.perf_counter()
            score_cur = cur.score[0] if unblock is None else cur.score[0] * unblock[0]
            route = self._route(frame, ground, obstacles[0], score_cur, goal)
            mode = cfg.memory_in_grid
            if mode == "stall":
                mode = "near" if self._memory_hold > 0 else "off"
            if mode != "off":
                state, score = self.memory.body_layers(
                    np.asarray(frame.pose, float), semantic_only=mode == "semantic"
                )
                if mode != "semantic":
                    state = select_memory(
                        state,
                        score,
                        mode,
                        cfg.acmap.bev,
                        near_radius=cfg.memory_near_radius,
                        clear_score=cfg.memory_clear_score,
                    )
                grid = with_memory(grid, state, score, keep_clear=_footprint_zone(cfg))
                self.record.grid = grid
            times["route"] = _ms(t)
        people = None
        traffic = None
        self._yield_hold = False
        yield_zone = None
        t = time.perf_counter()
        if self.tracker is not None:
            pose = np.asarray(frame.pose, float)
            world = body_to_world(pose, self._people)
            self.tracker.update(world, frame.step * cfg.env_dt, view=self._camera_view(frame))
            people = torch.as_tensor(self.tracker.state_body(pose), dtype=torch.float32)
            if self.traffic is not None:
                t_now = frame.step * cfg.env_dt
                walked = [np.concatenate([tr.pos, tr.vel]) for tr in self.tracker.tracks if tr.unseen == 0.0]
                self.traffic.update(np.array(walked).reshape(-1, 4), t_now, anchor=pose[:2])
                cells = body_to_world(pose, bev_cells(cfg.acmap.bev))
                traffic = self.traffic.traffic_at(cells).reshape(cfg.acmap.bev.nx, cfg.acmap.bev.ny)
                self.record.traffic = traffic
            if self._yield_radius > 0 and cfg.yield_in_mpc:
                yield_zone = (self._yield_radius + cfg.yield_margin, cfg.yield_cone_deg, cfg.yield_away_speed)
                # the command-time cap (`_yield_cap`) while someone is in the zone
                self._yield_hold = _yielding(people, yield_zone[0], cfg)
            elif self._yield_radius > 0 and _yielding(people, self._yield_radius + cfg.yield_margin, cfg):
                # A judge that gave people a radius (a yield instruction) asked the robot not to
                # move toward anyone within it: hold still (turning is allowed) while a tracked
                # person who is not walking away is there, seen now or a moment ago (the camera's
                # 90 degrees miss people beside the robot's path); with `yield_creep`, move
                # toward none of them faster than that.
                if cfg.yield_creep > 0:
                    self._yield_hold = True
                else:
                    self.person_scale = 0.0
        if cfg.escape_people > 0 and cfg.mpc.escape_slack is not None:
            near = [torch.as_tensor(self._people, dtype=torch.float32).reshape(-1, 2)]
            if people is not None:
                near.append(people[:, :2])
            grid = escapable_near(grid, torch.cat(near), cfg.escape_people)
            self.record.grid = grid
        self._remember_guard_grid(grid, people, np.asarray(frame.pose, float))
        times["people"] = _ms(t)
        t = time.perf_counter()
        survey = (
            self._survey_plan(frame, grid)
            or self._seek_plan(frame, grid)
            or self._gate_look_plan(frame, grid)
        )
        if survey is not None:
            # Recorded apart from "plan": the control-step benchmark times MPC decisions only.
            self.plan = survey
            self.plan_pose, self.plan_time = np.asarray(frame.pose, float), now
            times["survey"] = _ms(t)
            times["total"] = _ms(t0)
            self.record.current, self.record.plan = cur, self.plan
            return
        self.plan = self.planner.plan(
            grid,
            goal,
            self.v_prev,
            self.w_prev,
            route=route,
            people=people,
            stalled=self._stall,
            yield_zone=yield_zone,
            traffic=None if traffic is None else torch.from_numpy(traffic),
        )
        times["plan"] = _ms(t)
        self.plan_pose, self.plan_time = np.asarray(frame.pose, float), now
        times["total"] = _ms(t0)
        self.record.current, self.record.plan = cur, self.plan
        if self.plan.is_stop:
            log.debug("Δ %d: %s (%s)", tick.delta_index, self.plan.status.name, self.plan.message)

    def _first_wait_turn(self, frame: Frame) -> Plan | None:
        """The turn toward the goal while the first answer is awaited (`first_wait_turn`), or
        None: off, the goal already within the view rule's field, or the base refusing it."""
        cfg, mpc = self.cfg, self.cfg.mpc
        if not cfg.first_wait_turn or self._stall >= 2:
            return None
        field = cfg.first_wait_turn_deg
        if field is None:
            field = cfg.acmap.camera.hfov_deg / 2.0 - mpc.fov_margin_deg
        bearing = frame.goal_bearing
        if abs(bearing) <= math.radians(field):
            return None
        s = 1 if bearing > 0 else -1
        message = "waiting for the first answer: turning toward the goal"
        return Plan.rotation(s, mpc.horizon, mpc.rotate_speed, message)

    def _survey_plan(self, frame: Frame, grid: CostGrid) -> Plan | None:
        """The survey turn's ROTATE plan while it lasts (`NavigatorConfig.survey`,
        `survey_pair`), else None."""
        cfg = self.cfg
        wanted = cfg.survey or (cfg.survey_pair and self._pair_wanted)
        if not wanted or not frame.instruction or self._survey == math.inf:
            return None
        yaw = float(frame.pose[2])
        self._survey, plan = self._turn_step(
            self._survey, self._survey_yaw, yaw, cfg.survey_turn, 1, grid,
            "surveying: one turn to see what the instruction names", "survey",
        )  # fmt: skip
        self._survey_yaw = yaw
        return plan

    def _pace_hold(self, yaw: float, direction: int) -> bool:
        """Whether a turn on the spot in `direction` at heading `yaw` holds this Delta
        (`NavigatorConfig.turn_pace`): one more Delta of rotation would take the camera more
        than `turn_pace` past the heading of the frame the judge was last asked on, and it has
        not held `turn_pace_wait` seconds for it yet. Nothing in flight: no hold."""
        cfg = self.cfg
        asked = self.scheduler.asked
        if cfg.turn_pace <= 0.0 or asked is None:
            return False
        if int(asked.step) != self._paced_for:  # a newly asked frame: a new wait
            self._paced_for, self._paced_wait = int(asked.step), 0.0
        # Radians turned past the asked heading (negative: not yet at it, so no hold).
        ahead = direction * math.remainder(yaw - float(asked.pose[2]), 2.0 * math.pi)
        step = cfg.mpc.rotate_speed * cfg.mpc.delta
        if ahead + step <= cfg.turn_pace + 1e-9 or self._paced_wait >= cfg.turn_pace_wait - 1e-9:
            return False
        self._paced_wait += cfg.mpc.delta
        return True

    def _turn_step(
        self,
        turned: float | None,
        prev_yaw: float,
        yaw: float,
        total: float,
        direction: int,
        grid: CostGrid,
        message: str,
        what: str,
    ) -> tuple[float, Plan | None]:
        """One Delta of a turn on the spot of `total` radians (the survey, the look-around):
        the radians turned so far (None: starting now) and the ROTATE plan (a LOOK hold while
        `turn_pace` waits for the judge), or (inf, None) once the turn is done or its footprint
        sweep is unsafe."""
        turned = 0.0 if turned is None else turned + abs(math.remainder(yaw - prev_yaw, 2.0 * math.pi))
        # Stop half a Delta of rotation early: the last command finishes the turn.
        if turned < total - 0.5 * self.cfg.mpc.rotate_speed * self.cfg.mpc.delta:
            if self._pace_hold(yaw, direction):
                hold = f"{message}: holding for the judge's view"
                return turned, Plan.stopped(PlanStatus.LOOK, self.cfg.mpc.horizon, hold)
            plan = self.planner.turn(grid, direction, message)
            if plan is not None:
                return turned, plan
            log.debug("%s skipped: the rotation sweep is unsafe", what)
        return math.inf, None

    def _route(
        self,
        frame: Frame,
        ground: torch.Tensor,
        obstacles: torch.Tensor,
        score_cur: torch.Tensor,
        goal: torch.Tensor,
    ) -> RouteTarget | None:
        """Record the current frame in the route memory and route to the goal through it.
        `ground`: (nx, ny) the cells where the frame's depth meets ground the map may judge
        (`grid.depth_ground`, less unnamed ground unless `NavigatorConfig.unnamed_ground` is "blocked")."""
        cfg = self.cfg
        assert self.memory is not None
        thr = cfg.acmap.selection.tau if cfg.mpc.hard_threshold is None else cfg.mpc.hard_threshold
        observed = ground | obstacles
        blocked = obstacles | (ground & (score_cur < thr))
        cost = 1.0 - score_cur.clamp(0.0, 1.0)
        pose = np.asarray(frame.pose, float)
        self.memory.update(
            pose,
            observed,
            blocked,
            cost,
            self._people_ground,
            semantic=ground & (score_cur < thr),
            obstacles=obstacles,
        )
        goal_world = body_to_world(pose, np.array([[float(goal[0]), float(goal[1])]]))[0]
        self._check_probe(pose, frame.step * cfg.env_dt)
        target, fences, aimed = goal_world, (), True
        if self._gate is not None:
            a, b, nrm = self._gate
            e = (b - a) / max(float(np.linalg.norm(b - a)), 1e-6)
            target = (a + b) / 2 + cfg.gate_beyond * nrm
            fences = ((a - 0.3 * e, a - cfg.gate_fence * e), (b + 0.3 * e, b + cfg.gate_fence * e))
        elif self._probe is not None:
            target = self._probe[0]
        elif self._seek is not None and not self._gate_done and self._seek_turn is None:
            away = pose[:2] - self._seek
            target = self._seek + cfg.seek_stand * away / max(float(np.linalg.norm(away)), 1e-6)
        else:
            aimed = False
        discs = tuple(self._zone_discs()) if cfg.keep_away_memory else ()
        guide = self.memory.route(pose, target, fences, discs)
        now = frame.step * cfg.env_dt
        self._gate_held = False
        if self._gate is not None:
            if (
                guide is not None
                and cfg.gate_through
                and self._gate_cross is None
                and not _path_crosses(guide.path, self._gate[0], self._gate[1])
            ):
                log.debug("route: the way to the gate goes round the pair, not through it")
                guide = self._gate_approach_route(pose, fences, discs)
                if guide is None and self._at_gate_near_side(pose):
                    self.record.route = None
                    return self._straight_through(pose, target)
            if guide is not None:
                self._gate_route = (guide, now)
            elif self._gate_route is not None and now - self._gate_route[1] <= cfg.gate_hold:
                self._gate_held = True
                guide = self._gate_route[0].seen_from(pose[:2], self.memory.cfg.view_distance)
                age = now - self._gate_route[1]
                log.debug("route: no way to the gate; following the one of %.1f s ago", age)
        if guide is None and aimed:  # no way to the gate or the look-out: the goal's
            guide = self.memory.route(pose, goal_world, discs=discs)
        if guide is None and discs:
            guide = self.memory.route(pose, goal_world)  # no way round a zone: the MPC decides
        if guide is not None:
            self._last_route = (guide, now)
        elif (
            cfg.route_hold > 0
            and self._last_route is not None
            and now - self._last_route[1] <= cfg.route_hold
        ):
            guide = self._last_route[0].seen_from(pose[:2], self.memory.cfg.view_distance)
            log.debug("route: none found; following the one of %.1f s ago", now - self._last_route[1])
        self.record.route = guide
        if guide is None:
            return None
        aim = torch.as_tensor(guide.to_body(guide.view_point, pose), dtype=torch.float32)
        memory = self.memory

        def free(points: torch.Tensor) -> torch.Tensor:
            # Ground under the robot's own footprint is free (the robot stands there), though
            # the camera, seeing the ground only from ~0.56 m ahead, never saw it.
            pts = points.detach().cpu().numpy()
            under = np.linalg.norm(pts, axis=-1) <= memory.cfg.free_radius
            return torch.from_numpy(memory.free_at(pts, pose) | under)

        return RouteTarget(
            field=guide.body_field(pose, cfg.acmap.bev), aim=aim, distance=guide.distance, free=free
        )

    def _gate_near_point(self) -> np.ndarray:
        """The point `gate_beyond` short of the set gap's middle on the robot's side."""
        assert self._gate is not None
        a, b, nrm = self._gate
        return (a + b) / 2 - self.cfg.gate_beyond * nrm

    def _at_gate_near_side(self, pose: np.ndarray) -> bool:
        """Within `gate_approach` of `_gate_near_point` (False with `gate_approach` 0)."""
        reach = self.cfg.gate_approach
        return reach > 0 and float(np.linalg.norm(pose[:2] - self._gate_near_point())) <= reach

    def _straight_through(self, pose: np.ndarray, target: np.ndarray) -> RouteTarget:
        """The guide of a robot at the gap's near side whose route to the gate's target goes
        round the pair (`gate_approach`): straight through the gap's middle to the target. The
        field is the straight-line distance to the target, the aim the gap's middle; the MPC
        grid and the veto still read the current map."""
        assert self._gate is not None
        a, b, _ = self._gate
        mid = (a + b) / 2
        body = world_to_body(pose, np.stack([mid, np.asarray(target, float)]))
        cells = bev_cell_centres(self.cfg.acmap.bev)
        field = torch.linalg.norm(cells - torch.as_tensor(body[1], dtype=cells.dtype), dim=-1).float()
        distance = float(np.linalg.norm(pose[:2] - mid) + np.linalg.norm(mid - np.asarray(target, float)))
        log.debug("route: round the pair from its near side; straight through the gap instead")
        return RouteTarget(
            field=field, aim=torch.as_tensor(body[0], dtype=torch.float32), distance=distance, free=None
        )

    def _gate_approach_route(self, pose: np.ndarray, fences: tuple, discs: tuple) -> RouteGuide | None:
        """`gate_approach`: the route to `_gate_near_point`, for a robot farther than
        `gate_approach` from it; else None."""
        if self.cfg.gate_approach <= 0 or self._at_gate_near_side(pose):
            return None
        near = self._gate_near_point()
        guide = self.memory.route(pose, near, fences, discs)
        if guide is not None:
            log.debug("route: to the gap's near side first (%.2f, %.2f)", near[0], near[1])
        return guide

    def _update_gate(self, tick: TickState, pose: np.ndarray) -> None:
        """A pivot answer naming the instruction's pass-between pair ("through") fixes the gate
        the route must cross, in the world frame (the pair's ground points); one stating the
        pair's classes (`pair_classes`) asks for the survey turn (`survey_pair`)."""
        pivot = tick.pivot
        if pivot is not None and pivot.answer.pair_classes:
            self._pair_wanted = True
        if pivot is None or self._gate_done or self.memory is None:
            return
        dets = pivot.detections
        pp = np.asarray(pivot.frame.pose, float)
        usable = self._usable_members(pivot)
        through = pivot.answer.through
        if through is not None:
            i, j = through
            if j < len(dets) and usable[i] and usable[j]:
                a, b = body_to_world(pp, np.array([dets[i].ground_xy, dets[j].ground_xy], float))
                self._set_gate(a, b, pose)
                return
        if not self.cfg.seek_named or self._gate is not None:
            return
        named = [k for k in pivot.answer.named if k < len(dets) and usable[k]]
        seen = [dets[k].ground_xy for k in named if dets[k].ground_xy is not None]
        for xy in body_to_world(pp, np.array(seen, float).reshape(-1, 2)):
            self._remember_named(xy)
        pair = self._named_pair()
        if pair is not None:
            self._set_gate(*pair, pose)
            self._seek = None
        elif self._named and self._seek_turn != math.inf:
            self._seek = max(self._named, key=lambda m: m[1])[0].copy()

    def _usable_members(self, pivot: Pivot) -> np.ndarray:
        """(len(detections),) bool: a detection with a ground point, and for the instructed
        pair's members one whose box's foot is not hidden behind a nearer surface
        (`pair_foot_ratio`; an unreadable ratio keeps the sighting)."""
        dets = pivot.detections
        ok = np.array([d.ground_xy is not None for d in dets], bool)
        members = set(pivot.answer.named) | set(pivot.answer.through or ())
        idx = [k for k in sorted(members) if k < len(dets) and ok[k]]
        if not idx or self.cfg.pair_foot_ratio <= 0.0:
            return ok
        depth = np.asarray(pivot.frame.depth)
        if depth.ndim != 2:
            log.warning("pivot depth of shape %s; pair sightings unchecked", depth.shape)
            return ok
        ratio = box_foot_ratio(np.array([dets[k].box for k in idx], float), depth)
        ok[idx] = ~(ratio < self.cfg.pair_foot_ratio)  # NaN compares False: kept
        return ok

    def _seek_plan(self, frame: Frame, grid: CostGrid) -> Plan | None:
        """Within `seek_look` of the one remembered member of the instructed pair: one turn on
        the spot (toward the member first) to look for its partner; else None."""
        cfg = self.cfg
        if self._seek is None or self._gate is not None or self._gate_done:
            return None
        pose = np.asarray(frame.pose, float)
        if self._seek_turn is None and math.dist(pose[:2], self._seek) > cfg.seek_look:
            return None
        yaw = float(pose[2])
        if self._seek_turn is None:
            rel = self._seek - pose[:2]
            side = math.remainder(math.atan2(rel[1], rel[0]) - yaw, 2.0 * math.pi)
            self._seek_dir = 1 if side >= 0 else -1
        self._seek_turn, plan = self._turn_step(
            self._seek_turn, self._seek_yaw, yaw, 2.0 * math.pi, self._seek_dir, grid,
            "looking round for the instructed pair", "look-around",
        )  # fmt: skip
        self._seek_yaw = yaw
        if plan is None:
            self._start_probe(self._seek, frame.step * cfg.env_dt)
            self._seek = None
        return plan

    def _gate_look_plan(self, frame: Frame, grid: CostGrid) -> Plan | None:
        """`gate_look`: while the held route stands in for a failed one to the gate, a turn on
        the spot toward the gap's middle, then a LOOK hold facing it; else None."""
        cfg = self.cfg
        if not cfg.gate_look or not self._gate_held or self._gate is None:
            return None
        a, b, _ = self._gate
        rel = (a + b) / 2 - np.asarray(frame.pose[:2], float)
        side = math.remainder(math.atan2(rel[1], rel[0]) - float(frame.pose[2]), 2.0 * math.pi)
        if abs(side) <= cfg.gate_look_cone:
            return Plan.stopped(
                PlanStatus.LOOK, cfg.mpc.horizon, "facing the instructed gap: no route to it yet"
            )
        return self.planner.turn(grid, 1 if side > 0 else -1, "turning to face the instructed gap")

    def _start_probe(self, member: np.ndarray, now: float) -> None:
        """After a look-around that found no partner of `member`: a probe toward the ring's
        most unseen arc (`seek_probe`), if one is left and worth it."""
        cfg = self.cfg
        if self._probes_left <= 0 or self.memory is None or self._gate is not None or self._gate_done:
            return
        counts = self.memory.unseen_ring(member, *cfg.probe_ring, bins=cfg.probe_bins)
        arcs = counts + np.roll(counts, 1) + np.roll(counts, -1)
        k = int(np.argmax(arcs))
        if arcs[k] < cfg.probe_min_cells:
            return
        bearing = (k + 0.5) * 2.0 * math.pi / cfg.probe_bins
        point = member + 0.5 * sum(cfg.probe_ring) * np.array([math.cos(bearing), math.sin(bearing)])
        self._probe, self._probes_left = (point, now), self._probes_left - 1
        log.debug("probing for the partner at (%.2f, %.2f): %d cells unseen", *point, int(arcs[k]))

    def _check_probe(self, pose: np.ndarray, now: float) -> None:
        """The probe is done once a gate is set, the robot is within `probe_reach` of its point
        or `probe_time` has passed."""
        if self._probe is None:
            return
        point, t0 = self._probe
        if (
            self._gate is not None
            or self._gate_done
            or math.dist(pose[:2], point) <= self.cfg.probe_reach
            or now - t0 > self.cfg.probe_time
        ):
            self._probe = None

    def _remember_named(self, xy: np.ndarray) -> None:
        """Fold a sighting into the nearest remembered member within `named_merge` (running
        mean), else remember a new one."""
        xy = np.asarray(xy, float)
        d = [float(np.linalg.norm(p - xy)) for p, _ in self._named]
        k = int(np.argmin(d)) if d else -1
        if k >= 0 and d[k] < self.cfg.named_merge:
            p, n = self._named[k]
            self._named[k] = ((p * n + xy) / (n + 1), n + 1)
        else:
            self._named.append((xy.copy(), 1))

    def _named_pair(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The closest two remembered members between `named_merge` (closer, they are one
        object whose sightings drifted) and `named_max_gap` apart, or None."""
        best, out = math.inf, None
        for k, (p, _) in enumerate(self._named):
            for q, _ in self._named[k + 1 :]:
                d = float(np.linalg.norm(p - q))
                if self.cfg.named_merge <= d <= self.cfg.named_max_gap and d < best:
                    best, out = d, (p, q)
        return out

    def _set_gate(self, a: np.ndarray, b: np.ndarray, pose: np.ndarray) -> None:
        width = float(np.linalg.norm(np.asarray(b, float) - np.asarray(a, float)))
        if width < self.cfg.gate_min_width:  # one object seen twice, not a pair: no gate
            log.debug("gate: members %.2f m apart are one object; ignored", width)
            return
        if self._gate is not None:  # a gate seen again: its route stands; one moved: forgotten
            moved = float(np.linalg.norm((a + b) / 2 - (self._gate[0] + self._gate[1]) / 2))
            if moved > self.cfg.named_merge:
                self._gate_route = None
        e = (b - a) / max(float(np.linalg.norm(b - a)), 1e-6)
        nrm = np.array([-e[1], e[0]])
        if float(np.dot(pose[:2] - (a + b) / 2, nrm)) > 0:
            nrm = -nrm  # from the robot's side through the gap
        if self._gate_cross is not None:  # crossed, not yet `gate_past` beyond: keep going on
            nrm = nrm if float(np.dot(nrm, self._gate_cross)) > 0 else -nrm
            self._gate_cross = nrm.copy()
        self._gate = (np.asarray(a, float), np.asarray(b, float), nrm)

    def _check_gate(self, pose: np.ndarray) -> None:
        """The gate is done once the robot's centre crossed the segment between the pair
        (between the last decision and this one) and then got `gate_past` metres beyond its
        line; back on the near side first, it must cross again. Until it crosses, the route
        aims through the gap from whichever side the robot is on: a robot that went round the
        pair (the route may leave the fences' ends) comes back through it."""
        if self._gate is None:
            return
        a, b, nrm = self._gate
        prev = self._gate_prev if self._gate_prev is not None else pose[:2]
        self._gate_prev = np.asarray(pose[:2], float).copy()
        mid = (a + b) / 2
        if self._gate_cross is not None:
            past = float(np.dot(pose[:2] - mid, self._gate_cross))
            if past >= self.cfg.gate_past:
                log.debug("passed the instructed gap")
                self._gate, self._gate_done, self._gate_cross = None, True, None
            elif past < 0.0:
                self._gate_cross = None  # back on the near side: through it again
            return
        if _segments_cross(prev, pose[:2], a, b):
            if float(np.dot(pose[:2] - mid, nrm)) >= self.cfg.gate_past:
                log.debug("passed the instructed gap")
                self._gate, self._gate_done = None, True
                return
            self._gate_cross = nrm.copy()  # the route keeps aiming beyond the gap
            return
        if float(np.dot(pose[:2] - mid, nrm)) > 0:
            self._gate = (a, b, -nrm)

    def _pivot_maps(self, tick: TickState) -> PivotMaps:
        """Grounding + the judge's answer on the pivot frame -> the four components and maps."""
        cfg = self.cfg
        pivot = tick.pivot
        assert pivot is not None
        answer = pivot.answer
        self._pair_labels.update(normalize_label(lab) for lab in answer.pair_classes)
        if cfg.pool_surfaces:
            if self._pooled_query != pivot.query_id or self._pooled_answer is None:
                surfaces = pool_surface_verdicts(answer.surfaces, self._surface_scores)
                self._pooled_query = pivot.query_id
                self._pooled_answer = dataclasses.replace(answer, surfaces=surfaces)
            answer = self._pooled_answer
        inputs = to_acmap_inputs(
            answer, pivot.detections, unmentioned=cfg.unmentioned, camera=cfg.acmap.camera
        )
        if cfg.surface_memory:
            inputs = self._remembered_surfaces(inputs)
        o = inputs.objects
        n = len(pivot.detections)
        if cfg.standing_verdicts and cfg.instruction_keep_away:
            for label, dist in pivot.answer.keep_away:
                self._stand(normalize_label(label), 0.0, dist)
        if cfg.standing_verdicts and cfg.instruction_yield and pivot.answer.yield_distance > 0:
            self._yield_radius = max(self._yield_radius, pivot.answer.yield_distance)
        raw_radius = o.radius[0, :n]
        people = torch.tensor([d.label == "person" for d in pivot.detections], dtype=torch.bool)
        if n:
            radius, scores, obstacle = o.radius.clone(), o.scores.clone(), o.obstacle.clone()
            keep = ~people & (radius[0, :n] > 0)
            if cfg.standing_verdicts and bool(people.any()):
                judged = float(radius[0, :n][people].max())
                if judged > cfg.person_radius:
                    self._yield_radius = max(self._yield_radius, judged)
                radius[0, :n] = torch.where(
                    people, radius[0, :n].clamp_min(self._yield_radius), radius[0, :n]
                )
            if cfg.standing_verdicts:
                self._remember_standing(pivot.detections, scores[0, :n], radius[0, :n], keep)
                self._apply_standing(pivot.detections, scores[0, :n], obstacle[0, :n], radius[0, :n])
            raw_radius = radius[0, :n]
            raw = dataclasses.replace(o, radius=radius, scores=scores, obstacle=obstacle & o.mask)
            inputs = dataclasses.replace(inputs, objects=self._holes(raw, people, pivot.detections))
        probs = self._probs(pivot.frame, inputs.labels)
        maps = build_frame_maps(
            probs,
            inputs.label_scores,
            self._soft_people_holes(inputs.objects, people),
            cfg.acmap,
            zone_scores=inputs.zone_scores,
            gaps=inputs.gaps,
        )
        depth = torch.from_numpy(np.nan_to_num(np.asarray(pivot.frame.depth, np.float32), nan=0.0))[None]
        hidden = None
        if self._soft_people_on():
            lifted = lift_depth_strided(depth, cfg.acmap, cfg.mpc)
            mine, hidden = self._soft_people_layers(pivot.detections, lifted)
            obstacles = depth_obstacles(depth, cfg.acmap, cfg.mpc, lifted=lifted, exclude=mine)
        else:
            obstacles = depth_obstacles(depth, cfg.acmap, cfg.mpc)
        o = inputs.objects
        acm = cfg.acmap
        bev_h, cov = rasterize_ground(maps.heading, acm.camera, acm.bev)
        pref = torch.where(cov, bev_h, torch.ones_like(bev_h))
        half = object_half_widths(o, acm.camera)
        gap_bev = gap_map_bev(o, inputs.gaps, half, acm.bev, gamma=acm.gamma)
        pref = pref * gap_bev
        unblock = None
        through = pivot.answer.through
        if cfg.gap_unblock == "all" and bool(inputs.gaps.mask.any()):
            unblock = gap_bev
        elif cfg.gap_unblock == "instructed" and through is not None:
            i, j = through
            if j < o.mask.shape[1] and bool(o.mask[0, i]) and bool(o.mask[0, j]):
                pair = GapPairs(torch.tensor([[[i, j]]]), torch.ones(1, 1, dtype=torch.bool))
                unblock = gap_map_bev(o, pair, half, acm.bev, gamma=acm.gamma)
        return PivotMaps(
            delta_index=pivot.delta_index,
            pose=np.asarray(pivot.frame.pose, float),
            labels=list(inputs.labels),
            label_scores=inputs.label_scores,
            detections=tuple(pivot.detections),
            scores=o.scores[0, :n].numpy().astype(float),
            obstacle=o.obstacle[0, :n].numpy().astype(bool),
            radius=raw_radius.numpy().astype(float),
            maps=maps,
            obstacles=obstacles,
            preference=pref,
            hidden=hidden,
            unblock=unblock,
        )

    def _ground_memory(
        self,
        grid: CostGrid,
        cur: FrameMaps,
        named: torch.Tensor,
        obstacles: torch.Tensor,
        pose: np.ndarray,
        now: float,
    ) -> CostGrid:
        """Record in the ground memory what this current frame judged (covered, named by the
        pivot's categories, no depth obstacle): forbidden where BEV(M^T) is below the current
        cells' hard threshold and at least `ground_memory_mass` of the P_c mass lies on surfaces
        judged below `ground_memory_score`, traversable elsewhere; block what it remembers
        outside the view."""
        cfg = self.cfg
        assert self.ground_memory is not None
        camera, bev = cfg.acmap.camera, cfg.acmap.bev
        terrain, _ = rasterize_ground(cur.terrain[:1], camera, bev)
        mass, _ = rasterize_ground(self._forbidden_mass, camera, bev)
        thr = cfg.acmap.selection.tau if cfg.mpc.hard_threshold is None else cfg.mpc.hard_threshold
        judged = cur.coverage & (named >= cfg.unnamed_mass) & ~obstacles
        forbidden = judged & (terrain[0] < thr) & (mass[0] >= cfg.ground_memory_mass)
        mask = self.ground_memory.update(pose, forbidden, judged, now)
        grid = with_ground_memory(grid, mask, keep_clear=_footprint_zone(cfg))
        if cfg.forbidden_margin > 0:  # ring the forbidden ground the grid blocks, and only it
            grid = with_margin(grid, mask & grid.blocked[0], cfg.forbidden_margin)
        return grid

    def _remembered_surfaces(self, inputs: ACMapInputs) -> ACMapInputs:
        """`inputs` with every surface label an earlier answer named and this one did not
        appended, at its newest score (`NavigatorConfig.surface_memory`)."""
        scores = inputs.label_scores.reshape(-1).tolist()
        named = {
            normalize_label(lab): (lab, float(sc)) for lab, sc in zip(inputs.labels, scores, strict=True)
        }
        self._surface_memory.update(named)
        extra = [v for k, v in self._surface_memory.items() if k not in named]
        if not extra:
            return inputs
        ls = torch.cat(
            [inputs.label_scores, torch.tensor([[sc for _, sc in extra]], dtype=inputs.label_scores.dtype)], 1
        )
        return dataclasses.replace(
            inputs, labels=[*inputs.labels, *(lab for lab, _ in extra)], label_scores=ls
        )

    def _remember_standing(
        self, detections: Sequence[Detection], scores: torch.Tensor, radius: torch.Tensor, keep: torch.Tensor
    ) -> None:
        """Record the keep-away verdicts of a pivot answer by label (the largest radius, the
        lowest score seen in the episode)."""
        for d, sc, r, k in zip(detections, scores.tolist(), radius.tolist(), keep.tolist(), strict=True):
            if not k:
                continue
            self._stand(normalize_label(d.label), sc, r)

    def _stand(self, key: str, score: float, radius: float) -> None:
        """Record a standing keep-away verdict on label `key`: the lowest score and the largest
        radius given it in the episode."""
        old = self._standing.get(key)
        self._standing[key] = (score, radius) if old is None else (min(old[0], score), max(old[1], radius))

    def _apply_standing(
        self,
        detections: Sequence[Detection],
        scores: torch.Tensor | np.ndarray,
        obstacle: torch.Tensor | np.ndarray,
        radius: torch.Tensor | np.ndarray,
    ) -> None:
        """In place (tensors or arrays): detections of a label with a standing keep-away verdict
        get at least its radius and at most its score, as obstacles. The instruction does not change during an
        episode, but a later pivot whose frame missed the object (or an answer that forgot
        it) would otherwise drop the object from the redetection vocabulary and its hole
        from M^C (measured: RECAST-MPC drove to 0.5 m of a printer it had to keep 1 m from)."""
        for j, d in enumerate(detections):
            st = self._standing.get(normalize_label(d.label))
            if st is None:
                continue
            scores[j] = min(float(scores[j]), st[0])
            radius[j] = max(float(radius[j]), st[1])
            obstacle[j] = True

    def _holes(
        self, objects: ObjectSet, people: torch.Tensor, detections: Sequence[Detection] = ()
    ) -> ObjectSet:
        """The M^C hole geometry of verdicts (`objects.radius` as the judge gave it).

        A person's hole has at least `person_radius`. A keep-away radius is a distance from the
        object's surface, but the ground point lies on its near face (the middle of the box's
        bottom edge), so the hole is centred half a width behind it, on the object's estimated
        centre (a square footprint of the box's metric half-width hw assumed), with radius
        r + `keep_away_extent` * hw + `keep_away_margin`. With `centre_holes` > 0, every other
        obstacle's hole moves onto its centre too (see there); with `centre_holes_scope` "pair",
        only the `detections` (one per object, in order) of the instructed pair's classes.
        """
        cfg = self.cfg
        cam = cfg.acmap.camera
        r, g = objects.radius[0].to(torch.float32), objects.ground_xy[0].to(torch.float32)
        if r.numel() == 0:
            return objects
        if cfg.yield_hole_radius is not None:
            r = torch.where(people, r.clamp_max(max(cfg.yield_hole_radius, cfg.person_radius)), r)
        keep = ~people & (r > 0) & objects.mask[0]
        hw = object_half_widths(objects, cam)[0]
        ray = g - torch.tensor([cam.mount_x, 0.0])
        unit = ray / torch.linalg.norm(ray, dim=-1, keepdim=True).clamp_min(1e-6)
        if cfg.centre_holes > 0.0:  # a named departure: holes on objects' centres
            plain = ~people & ~keep & objects.mask[0] & objects.obstacle[0].bool()
            if cfg.centre_holes_scope == "pair":
                names = [normalize_label(d.label) in self._pair_labels for d in detections]
                member = torch.zeros_like(plain)
                k = min(len(names), member.numel())
                member[:k] = torch.tensor(names[:k], dtype=torch.bool)
                plain = plain & member
            shift = hw.clamp_max(cfg.centre_holes)
            g = torch.where(plain[:, None], g + shift[:, None] * unit, g)
            r = torch.where(plain, torch.maximum(r, shift), r)
            objects = dataclasses.replace(objects, ground_xy=g[None], radius=r[None])
        if cfg.keep_away_surface:  # the surface zones keep the distance; M^C as in the paper
            rk = torch.where(people, r.clamp_min(cfg.person_radius), r)
            return dataclasses.replace(objects, radius=rk[None])
        centre = torch.where(keep[:, None], g + hw[:, None] * unit, g)
        rk = torch.where(keep, r + cfg.keep_away_extent * hw + cfg.keep_away_margin, r)
        rk = torch.where(people, rk.clamp_min(cfg.person_radius), rk)
        return dataclasses.replace(objects, ground_xy=centre[None], radius=rk[None])

    def _remember_zones(
        self,
        detections: Sequence[Detection],
        objects: ObjectSet,
        pose: np.ndarray,
        frame: Frame | None = None,
    ) -> None:
        """Record or move the world-frame zone of every detection with a standing keep-away
        verdict: its hole's centre and M^C's core radius (`collision.object_radii`), and with
        `keep_away_surface` the object's surface points seen in `frame`."""
        acm = self.cfg.acmap
        people_boxes = [d.box for d in detections if d.label == "person"]
        centres = body_to_world(pose, objects.ground_xy[0].numpy().astype(float))
        radii = objects.radius[0].tolist()
        for d, world, r, ok in zip(detections, centres, radii, objects.mask[0].tolist(), strict=True):
            key = normalize_label(d.label)
            if key not in self._standing or not ok:
                continue
            core = max(acm.radius, r) + acm.robot_half_width
            near = [
                k
                for k, (lab, xy, _) in enumerate(self._zones)
                if lab == key and float(np.linalg.norm(xy - world)) < self.cfg.zone_gate
            ]
            if near:
                k = near[0]
                self._zones[k] = (key, world, max(self._zones[k][2], core))
            else:
                k = len(self._zones)
                self._zones.append((key, world, core))
                self._zone_points.append(np.zeros((0, 2)))
            if self.cfg.keep_away_surface and frame is not None:
                pts = body_to_world(pose, _surface_points(frame, d, self.cfg, people_boxes))
                both = np.concatenate([self._zone_points[k], pts])
                self._zone_points[k] = np.unique(np.round(both / 0.1), axis=0) * 0.1

    def _zone_discs(self) -> list[tuple[np.ndarray, float]]:
        """World (centre, radius) discs of the remembered keep-away zones: one per zone, plus,
        with `keep_away_surface`, one per surface point (the judge's radius + the robot's
        half-width + `keep_away_surface_margin`)."""
        out = [(xy, r) for _, xy, r in self._zones]
        if self.cfg.keep_away_surface:
            for (label, _, _), pts in zip(self._zones, self._zone_points, strict=True):
                r = self._standing.get(label, (0.0, 0.0))[1]
                rr = r + self.cfg.acmap.robot_half_width + self.cfg.keep_away_surface_margin
                out += [(p, rr) for p in pts]
        return out

    def _zones_body(self, pose: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
        """(Z, 2) body-frame centres and (Z,) radii of the remembered keep-away zones' discs."""
        discs = self._zone_discs()
        xy = np.stack([d[0] for d in discs]) - pose[:2]
        c, s = math.cos(pose[2]), math.sin(pose[2])
        body = np.stack([c * xy[:, 0] + s * xy[:, 1], -s * xy[:, 0] + c * xy[:, 1]], -1)
        radii = torch.tensor([d[1] for d in discs], dtype=torch.float32)
        return torch.as_tensor(body, dtype=torch.float32), radii

    def _current_maps(self, frame: Frame, pv: PivotMaps) -> FrameMaps:
        """M^T and M^C of the current frame from the pivot's labels, with no judge call."""
        redet = redetect(
            self.detector,
            frame,
            pv.detections,
            pv.pose,
            pv.scores,
            pv.obstacle,
            pv.radius,
            safety=(*SAFETY_VOCABULARY, *self._standing),
            gate=self.cfg.match_gate,
        )
        v = redet.verdicts
        cfg = self.cfg
        self._detections = list(redet.detections)
        people = torch.tensor([d.label == "person" for d in redet.detections], dtype=torch.bool)
        radius = np.asarray(v.radius, float).copy()
        scores, obstacle = np.asarray(v.scores, float).copy(), np.asarray(v.obstacle, bool).copy()
        if cfg.standing_verdicts:
            self._apply_standing(redet.detections, scores, obstacle, radius)
            radius = np.where(people.numpy(), np.maximum(radius, self._yield_radius), radius)
        objects = self._holes(
            to_object_set(redet.detections, scores, obstacle, radius), people, redet.detections
        )
        if cfg.keep_away_memory:
            self._remember_zones(redet.detections, objects, np.asarray(frame.pose, float), frame)
        ground = np.array(
            [d.ground_xy for d in redet.detections if d.label == "person" and d.ground_xy is not None], float
        ).reshape(-1, 2)
        self._people_ground = ground  # the route memory's person clearance reads ground points
        measured = ground
        if cfg.person_point != "bottom":
            measured = self._person_points([d for d in redet.detections if d.label == "person"], frame)
        self._people = person_centres(measured, cfg.acmap.camera.mount_x, cfg.person_depth)
        close = any(
            g[0] > 0
            and math.hypot(*g) < cfg.person_slow_distance
            and abs(math.atan2(g[1], g[0])) < math.radians(60)
            for g in self._people
        )
        instructed = bool(frame.instruction) and (not cfg.person_slow_yield_only or self._yield_radius > 0)
        slow = close and (cfg.person_slow_uninstructed or instructed)
        self.person_scale = cfg.person_slow_factor if slow else 1.0
        probs = self._probs(frame, pv.labels)
        self._named_mass = probs.sum(1).clamp(0.0, 1.0)
        if self.ground_memory is not None:  # the P_c mass of the surfaces the judge forbids
            low = (pv.label_scores.reshape(-1) < cfg.ground_memory_score).to(probs.dtype)
            self._forbidden_mass = (probs * low[None, :, None, None]).sum(1).clamp(0.0, 1.0)
        holes = self._soft_people_holes(objects, people)
        return build_frame_maps(probs, pv.label_scores, holes, self.cfg.acmap)

    def _soft_people_on(self) -> bool:
        """`soft_people`, unless a yield instruction holds and `soft_people_yield` is off."""
        cfg = self.cfg
        return cfg.soft_people and (cfg.soft_people_yield or self._yield_radius <= 0)

    def _soft_people_holes(self, objects: ObjectSet, people: torch.Tensor) -> ObjectSet:
        """`objects` as the maps stamp them: with `soft_people`, people whose hole has the
        default radius (`person_radius`, no larger one from the judge) stamp no M^C hole."""
        if not self._soft_people_on() or objects.radius.shape[1] == 0:
            return objects
        n = people.shape[0]
        drop = torch.zeros_like(objects.obstacle, dtype=torch.bool)
        drop[0, :n] = people & (objects.radius[0, :n] <= self.cfg.person_radius + 1e-6)
        return dataclasses.replace(objects, obstacle=objects.obstacle.bool() & ~drop)

    def _soft_people_layers(
        self, detections: Sequence[Detection], lifted: tuple[torch.Tensor, torch.Tensor]
    ) -> tuple[torch.Tensor | None, torch.Tensor | None]:
        """With `soft_people`: the strided depth points on the detected people (1, P) bool and
        the BEV cells whose map value is their body (nx, ny) bool; (None, None) without."""
        cfg = self.cfg
        if not self._soft_people_on():
            return None, None
        ppl = [d for d in detections if d.label == "person" and d.ground_xy is not None]
        if not ppl:
            return torch.zeros(lifted[0].shape[:2], dtype=torch.bool), None
        boxes = torch.tensor([d.box for d in ppl], dtype=torch.float32)[None]
        size = boxes[..., 2:] - boxes[..., :2]
        pad = torch.cat([-size, size], -1) * cfg.soft_people_pad
        boxes = boxes + pad
        ground = torch.tensor([d.ground_xy for d in ppl], dtype=torch.float32)[None]
        stride = cfg.mpc.depth_stride
        mine = person_points(
            lifted[0],
            cfg.acmap.camera,
            stride,
            boxes,
            ground,
            cfg.soft_people_radius,
            min_height=cfg.mpc.depth_min_height,
        )
        return mine, person_cells(mine, cfg.acmap, stride)[0]

    def _near_objects(self, pv: PivotMaps, pose: np.ndarray) -> torch.Tensor:
        """(nx, ny) bool BEV cells within `margin_object_clear` of a ground point of this
        frame's detections or the pivot's (carried into this body frame)."""
        cfg = self.cfg
        pts = [np.asarray(d.ground_xy, float) for d in self._detections if d.ground_xy is not None]
        piv = [d.ground_xy for d in pv.detections if d.ground_xy is not None]
        if piv:
            world = body_to_world(np.asarray(pv.pose, float), np.array(piv, float))
            c, s = math.cos(pose[2]), math.sin(pose[2])
            rel = world - pose[:2]
            pts += list(np.stack([rel[:, 0] * c + rel[:, 1] * s, -rel[:, 0] * s + rel[:, 1] * c], 1))
        cells = bev_cell_centres(cfg.acmap.bev)
        near = torch.zeros(cells.shape[:2], dtype=torch.bool)
        for x, y in pts:
            near |= torch.hypot(cells[..., 0] - float(x), cells[..., 1] - float(y)) < cfg.margin_object_clear
        return near

    def _probs(self, frame: Frame, labels: list[str]) -> torch.Tensor:
        cam = self.cfg.acmap.camera
        if labels:
            p = self.segmenter.segment(frame, labels)
            return torch.from_numpy(np.ascontiguousarray(p, dtype=np.float32))[None]
        return torch.zeros(1, 0, cam.height, cam.width)


@functools.lru_cache(maxsize=4)
def _footprint_zone_cached(bev: BEVConfig, offsets: tuple[float, ...], radius: float) -> torch.Tensor:
    cells = bev_cell_centres(bev)
    zone = torch.zeros(cells.shape[:2], dtype=torch.bool)
    for o in offsets:
        zone |= torch.hypot(cells[..., 0] - o, cells[..., 1]) <= radius
    return zone


def _surface_points(
    frame: Frame, det: Detection, cfg: NavigatorConfig, exclude: Sequence[tuple[float, ...]] = ()
) -> np.ndarray:
    """(M, 2) body-frame ground positions of a detection's visible surface: every second depth
    pixel inside its box, lifted through the camera, at obstacle height (`MPCConfig.
    depth_min_height`..`depth_max_height`) and within the box's metric half-width + 0.5 m of
    its ground point (the background seen past the object's edges mostly lies farther; what
    of it lies within, e.g. the wall an object stands against, joins the zone: conservative).
    A real detector's box serves as well as the simulator's: no instance mask is needed.
    Pixels inside any box of `exclude` (the frame's people: someone walking past the object is
    not part of it) are left out."""
    cam, mpc = cfg.acmap.camera, cfg.mpc
    if det.ground_xy is None or frame.depth is None:
        return np.zeros((0, 2))
    depth = np.asarray(frame.depth, np.float32)
    h, w = depth.shape
    u0, v0, u1, v1 = det.box
    u0, u1 = max(int(u0), 0), min(math.ceil(u1), w)
    v0, v1 = max(int(v0), 0), min(math.ceil(v1), h)
    if u1 <= u0 or v1 <= v0:
        return np.zeros((0, 2))
    d = depth[v0:v1:2, u0:u1:2]
    ok = np.isfinite(d) & (d > 0)
    if len(exclude):
        uu, vv = np.meshgrid(np.arange(u0, u1, 2) + 0.5, np.arange(v0, v1, 2) + 0.5)
        for e0, f0, e1, f1 in exclude:
            ok &= ~((uu >= e0) & (uu <= e1) & (vv >= f0) & (vv <= f1))
    ray = pixel_rays(pixel_centres(cam, torch.float64)[v0:v1:2, u0:u1:2], cam).numpy()
    trans = camera_rotation(cam)[1].numpy()
    pts = np.where(ok[..., None], d[..., None], 0.0) * ray + trans
    ok &= (pts[..., 2] > mpc.depth_min_height) & (pts[..., 2] < mpc.depth_max_height)
    g = np.asarray(det.ground_xy, float)
    rng = float(np.hypot(g[0] - cam.mount_x, g[1]))
    spread = 0.5 * (u1 - u0) / cam.fx * rng + 0.5
    xy = pts[ok][:, :2]
    xy = xy[np.linalg.norm(xy - g, axis=1) <= spread]
    if cfg.keep_away_shadow > 0 and len(xy):
        ray_xy = xy - np.array([cam.mount_x, 0.0])
        ray_xy /= np.maximum(np.linalg.norm(ray_xy, axis=1, keepdims=True), 1e-9)
        steps = np.arange(1, math.floor(cfg.keep_away_shadow / 0.1 + 1e-9) + 1) * 0.1
        xy = np.concatenate([xy, *(xy + k * ray_xy for k in steps)])
    return xy


def _footprint_zone(cfg: NavigatorConfig) -> torch.Tensor:
    """(nx, ny) body-frame cells within 0.12 m of the footprint disc centres: the memory's
    0.2 m cells may claim the ground under them beside a wall; any farther remembered block
    stands (the camera cannot see a corner the robot is turning around)."""
    return _footprint_zone_cached(cfg.acmap.bev, tuple(cfg.mpc.footprint_offsets), 0.12)


def _segments_cross(p0: np.ndarray, p1: np.ndarray, a: np.ndarray, b: np.ndarray) -> bool:
    """True when segment p0-p1 meets segment a-b (touching counts; a zero-length p0-p1 never).

    The benchmark's metric uses the same test (`envs.metrics.crosses`); the policy does not
    import the benchmark (DESIGN.md's data flow), hence its own copy."""

    def orient(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> float:
        return float((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]))

    if float(np.hypot(*(np.asarray(p1) - np.asarray(p0)))) < 1e-9:
        return False
    d1, d2 = orient(a, b, p0), orient(a, b, p1)
    d3, d4 = orient(p0, p1, a), orient(p0, p1, b)
    return d1 * d2 <= 0 and d3 * d4 <= 0 and not (d1 == d2 == 0)


def _path_crosses(path: np.ndarray, a: np.ndarray, b: np.ndarray) -> bool:
    """Whether the polyline `path` (N, 2) meets the segment a-b (`_segments_cross` per leg)."""
    pts = np.asarray(path, float)
    return any(_segments_cross(p, q, a, b) for p, q in itertools.pairwise(pts))


def _yielding(people: torch.Tensor, radius: float, cfg: NavigatorConfig) -> bool:
    """True when a tracked person (P, 4) body-frame (x, y, vx, vy) is within `radius` ahead
    (|bearing| < `yield_cone_deg`) and not walking away faster than `yield_away_speed`."""
    return people_ahead(people, radius, cfg.yield_cone_deg, closing=-cfg.yield_away_speed)


def _ms(t0: float) -> float:
    return (time.perf_counter() - t0) * 1e3
