"""Parameters of the training-free navigator's planner: cost grid, MPPI, safety rules,
waypoint controller and watchdog, in one place.

The training-free variant of Section III-C ("It is also actionable with no learned decoder at
all"): the pivot and current AC maps are lifted into a world BEV cost grid and a sampling MPC
optimises unicycle rollouts on it. The paper gives no numbers for it; every default below is a
decision of this package, documented where it is declared. The map parameters (gamma, tau,
the r_cur window, the BEV grid, the camera) are *not* repeated here: they come from
`ACMapConfig`, which the planner receives beside this config.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["MPCConfig"]


@dataclass(frozen=True)
class MPCConfig:
    """Everything the planner, controller and watchdog need besides `ACMapConfig`.

    The velocity and acceleration limits equal `envs.robot.RobotLimits` (the limits every
    method runs under); they are declared here because the policy package never imports the
    environments. Only `v_min` is tighter: the camera looks forward, so the planner does not
    reverse into ground it cannot see.
    """

    # --- robot limits -------------------------------------------------------------------
    v_min: float = 0.0
    """Lowest planned speed, m/s. The robot may reverse at -0.3 m/s, but the camera never sees
    behind it, so the default plans forward motion only. At -0.3 (session 26, dynanav85
    offset 3, `docs/results/dynanav85_epyc_offset3/mpc_v_min_reverse.*`): SR / CR /
    compliance 64.7 / 72.9 / 85.9 against 68.2 / 72.9 / 92.2."""
    v_max: float = 1.0
    """Highest speed, m/s."""
    w_max: float = 1.0
    """Highest |yaw rate|, rad/s."""
    a_max: float = 1.5
    """Linear acceleration limit, m/s^2 (applied every `control_dt`, as the base does)."""
    alpha_max: float = 3.0
    """Angular acceleration limit, rad/s^2."""
    footprint_offsets: tuple[float, ...] = (-0.2, 0.0, 0.2)
    """Body-axis offsets (m) of the footprint disc centres (the 0.9 x 0.5 m capsule of
    `envs.robot`). The map's holes are inflated by the half-width, so every disc centre must
    stay out of unsafe cells; map *cost* is read at the centre (offset 0) only."""

    # --- time ---------------------------------------------------------------------------
    delta: float = 0.5
    """Delta, s: the planning period and the spacing of the returned waypoints."""
    horizon: int = 10
    """H waypoints (H * Delta = 5 s), as the decoders' trajectories."""
    substeps: int = 5
    """Integration steps per Delta. 5 makes the internal step 0.1 s, the env step, so rollouts
    follow the base's own rate-limited dynamics, and at v_max consecutive samples are 0.1 m
    apart: the rollout is already densified to the selection's 0.1 m spacing."""
    control_dt: float = 0.1
    """Controller period, s (the env's 10 Hz)."""

    # --- MPPI ---------------------------------------------------------------------------
    num_samples: int = 192
    """N sampled control sequences per iteration (a few fixed primitives included)."""
    iterations: int = 3
    """MPPI refinement iterations per call; the noise shrinks by `sigma_decay` each time."""
    sigma_v: float = 0.3
    """Std of the speed-command noise, m/s."""
    sigma_w: float = 0.5
    """Std of the yaw-rate-command noise, rad/s."""
    noise_beta: float = 0.7
    """AR(1) correlation of the noise between consecutive Delta steps: correlated noise
    samples sustained turns and speed changes instead of jitter the rate limits would erase."""
    sigma_decay: float = 0.6
    """Noise scale factor from one iteration to the next."""
    temperature: float = 0.05
    """MPPI temperature lambda on the cost scale below (costs are O(1))."""
    seed: int = 0
    """Seed of the planner's torch.Generator (same seed + same inputs -> same plan) when it is
    reset without one. `RecastMPCMethod` resets it with each episode's seed, so evaluations
    do not read this field: `--set mpc.seed=1` repeated all of the first 71 dynanav85 episodes
    of offset 3 exactly (session 26)."""

    # --- costs --------------------------------------------------------------------------
    w_goal: float = 1.0
    """Goal progress: w_goal (d_H - d_0) / (v_max H Delta), so a full-speed approach scores -1."""
    w_goal_path: float = 0.5
    """Extra weight on the mean distance over the waypoints (rewards early progress)."""
    w_map: float = 1.0
    """Map cost: w_map times the mean over the rollout of c = 1 - clamp(M_score / gamma, 0, 1)."""
    w_smooth: float = 0.1
    """Smoothness: mean squared command change per Delta, normalised by the acceleration limits.
    At 0.5 (session 26, dynanav85 offsets 2-3, `docs/results/dynanav85_epyc_offset*/mpc_w_smooth05.*`;
    aimed at the turn reversals while creeping that `scripts/diag_plan_time.py` counts): SR / CR /
    compliance 63.5 / 81.2 / 85.9 and 69.4 / 70.6 / 92.2 against 69.4 / 77.6 / 93.8 and 68.2 /
    72.9 / 92.2."""
    w_turn: float = 0.02
    """Small yaw-rate effort, mean (w / w_max)^2; breaks ties toward straight paths."""
    w_clearance: float = 0.0
    clearance: float = 0.3
    """Wall clearance (a named addition, the decaying inflation of navigation costmaps):
    w_clearance times the mean over the rollout and the footprint discs of
    max(0, 1 - d / clearance), d the distance (m) from a disc centre to the nearest blocked
    cell of the grid (blocked cells already hold the robot's half-width), so rollouts keep
    off walls and jambs that will soon be beside the robot, where the camera cannot see
    them. Off by default (w_clearance 0): on top of the route memory's clearance cost
    (`RouteConfig.clearance`), w_clearance 0.5 measured SR / CR / compliance 56.5 / 69.4 /
    78.1 on dynanav85 offset 0, against 60.0 / 65.9 / 78.1 without (office SR 92 to 76);
    with `memory_vouch` on, w_clearance 0.25 gave 67.1 / 64.7 / 79.7 against the defaults'
    65.9 / 68.2 / 85.9."""
    w_people: float = 2.0
    """Predicted people (`MPPIPlanner.solve(people=)`, a named addition: the tracked people's
    constant-velocity predictions): w_people * sum_t e^(-t / people_decay)
    max(0, people_soft - gap_t) dt, gap = footprint-edge to person-edge distance, m. At 1.0
    (session 25, dynanav85 offset 0, `docs/results/dynanav85_epyc/mpc_w_people1.*`): SR / CR /
    compliance 69.4 / 72.9 / 87.5 against 71.8 / 74.1 / 92.2."""
    w_people_hard: float = 20.0
    """The same weight for intrusion below `people_hard`: soft, so when every rollout meets
    someone the least intrusive (an evasive one) still wins over standing in their way.
    Measured with `w_people` 4.0 and this 60.0 on dynanav85 offsets 0-3 (session 19, AMD EPYC;
    `docs/results/dynanav85_epyc*/mpc_people_weights.*`): SR / CR / compliance 67.1 / 72.9 /
    82.8, 67.1 / 56.5 / 90.6, 54.1 / 67.1 / 87.5, 67.1 / 63.5 / 87.5 against 72.9 / 69.4 /
    84.4, 70.6 / 63.5 / 90.6, 57.6 / 68.2 / 81.2, 63.5 / 75.3 / 87.5 (SR 20 episodes won, 28
    lost; CR 34 better, 20 worse; collisions with people 678 -> 631 events)."""
    people_soft: float = 0.6
    people_hard: float = 0.25
    """The collision metric's 0.2 m plus slack."""
    people_horizon: float = 3.0
    """Seconds people are predicted ahead (constant velocity grows wrong beyond)."""
    people_decay: float = 1.5
    """Seconds: the near future of a prediction counts most. At 3.0 (session 26, dynanav85
    offsets 2-3, `docs/results/dynanav85_epyc_offset*/mpc_people_decay3.*`): SR / CR /
    compliance 58.8 / 75.3 / 96.9 and 69.4 / 71.8 / 92.2 against 69.4 / 77.6 / 93.8 and 68.2 /
    72.9 / 92.2."""
    people_fan_deg: float = 0.0
    """Degrees (a named addition; the paper predicts nobody): with it > 0, every person walking
    faster than `people_fan_speed` is predicted three ways, at constant velocity and at the
    same speed turned `people_fan_deg` to either side, and the people terms charge all three.
    Constant velocity's error grows with the horizon and is mostly sideways, where a walker's
    route bends (`scripts/diag_prediction.py`); the fan covers a turn either way. 0 (the
    default) predicts constant velocity alone. At 30 on dynanav85 offset 0 (session 45, AVX-512,
    `docs/results/dynanav85_avx512/mpc_fan30.*`): SR / CR / compliance 76.5 / 72.9 / 92.2,
    exposure 9.1 s, against the defaults' 84.7 / 72.9 / 92.2 and 7.6 s (SR 3 won, 10 lost; CR 4
    better, 4 worse); handed every person's true state in the lattice regime
    (`mpc_true_people_lattice_fan30.*`) 56.5 / 55.3 / 92.2 and 3.0 s against 82.4 / 57.6 / 100
    and 5.9 s (SR 22 lost, none won; CR 12 better, 10 worse): half the exposure and the same
    collision rate, 40 of its 43 first collisions with people who ignore the robot. The fan
    holds the robot back without taking it out of those people's way. Not adopted."""
    people_fan_speed: float = 0.3
    """m/s: people slower than this get no fan (`people_fan_deg`)."""
    people_pass_side: float = 0.0
    """Metres (a named addition, the pass-on-the-right convention of social navigation): with
    it > 0, every person walking at the robot (`oncoming_people`: toward it faster than
    `people_fan_speed`, within 45 degrees of head-on) gets a second prediction beside them,
    this far to the robot's left of them, so the people terms push the robot to pass them on
    its right. 0 (the default) adds nothing. At 0.5 on dynanav85 offset 0 (session 45, AVX-512,
    `docs/results/dynanav85_avx512/mpc_pass_side05.*`): SR / CR / compliance 81.2 / 72.9 / 93.8
    against the defaults' 84.7 / 72.9 / 92.2 (SR 2 won, 5 lost; CR 2 better, 2 worse; first
    collisions with people walking the robot's route the other way 30, as at the defaults);
    handed every person's true state in the lattice regime
    (`mpc_true_people_lattice_pass_side05.*`) 76.5 / 57.6 / 98.4 against 82.4 / 57.6 / 100 (CR 6
    better, 6 worse). The side the robot passes on is not what brings those collisions about.
    Not adopted."""
    people_veto_margin: float = 0.0
    """Metres (footprint edge to person edge): with it > 0, a hard people tier in the MPC's
    selection (`MPPIPlanner.solve`, a named addition, after the privileged expert's rule): a
    sample whose footprint comes within this margin of a predicted person within
    `people_horizon` seconds (the intrusion J = sum_t e^(-t / people_decay) max(0, margin -
    gap_t) dt > 0) counts only when no feasible sample keeps the margin; then the least
    intrusive wins (`w_people_veto` J on top of the cost). 0 (the default) disables it (the soft
    people term alone): at 0.3 it did not pay on dynanav85 offset 0 (session 38,
    `docs/results/dynanav85_epyc/mpc_people_veto03.*`, `mpc_true_people_veto03.*`), SR / CR /
    compliance 72.9 / 77.6 / 92.2 against the defaults' 82.4 / 74.1 / 92.2 (SR 10 episodes lost,
    2 won; CR 5 worse, 2 better), and with every person's true state
    (`scripts/diag_true_people.py`) 77.6 / 64.7 / 100 against 80.0 / 65.9 / 95.3. The privileged
    expert's local planner, whose rule this is, reaches CR 38.8 there with people seen only by a
    forward camera (`scripts/diag_expert_ladder.py`): the hard margin is not what it has and
    this lacks."""
    w_people_veto: float = 100.0
    """Weight of the intrusion J when no feasible sample keeps `people_veto_margin`."""
    w_traffic: float = 0.0
    """People traffic (`MPPIPlanner.solve(traffic=)`, a named addition): w_traffic times the
    mean of the traffic field (`recast_policy.runtime.people.TrafficMemory`: the ground tracked
    people walked over lately, in [0, 1)) at the rollout's centre over its last
    `traffic_tail` seconds, so the robot does not end its plans, where it would stand, in the
    lanes people walk. 0 (the default) disables it: at 0.5 on dynanav85 offset 0 (session 39,
    `docs/results/dynanav85_epyc/mpc_traffic05.*`) SR / CR / compliance 78.8 / 77.6 / 95.3
    against the defaults' 82.4 / 74.1 / 92.2 (CR 4 episodes better, 7 worse). What the
    privileged expert's foresight has and constant velocity lacks is the people's routes
    over the next 3 s (`scripts/diag_prediction.py`), not where they walked before."""
    traffic_tail: float = 1.0
    """Seconds at the end of each rollout the traffic term reads."""
    w_future: float = 0.0
    """Waiting in a walker's way (`recast_policy.planning.mpc.future_term`, a named addition after
    the privileged expert's `ExpertParams.w_future`): w_future * sum_t e^(-(t - people_horizon)
    / future_decay) max(0, future_margin - gap_t) dt over t in (people_horizon, future_horizon],
    the robot at the rollout's pose at t (its end pose once the rollout is over: it is taken to
    wait there) and each tracked person walking faster than `future_speed` at constant velocity.
    The people term ends at `people_horizon`, so a plan that stops in the way of someone walking
    at the robot 3-8 s out cost nothing, and standing still was the cheap plan while people who
    ignore the robot walk into it. 0 (the default) disables it: it did not pay on dynanav85
    offset 0 (session 50, `scripts/eval.py --method=mpc --set mpc.w_future=1.0`,
    `docs/results/dynanav85_avx512/mpc_future1.*`): SR / CR / compliance 83.5 / 69.4 / 93.8
    against the defaults' 82.4 / 69.4 / 92.2, 59 episodes with a collision either way (CR 1
    better, 1 worse); with `w_future` 2.0 and `threat_horizon` 2.0 (so the view and no-progress
    rules let the MPC evade, `mpc_future2_threat2.*`) 77.6 / 67.1 / 96.9 (SR 3 won, 7 lost; CR 4
    better, 2 worse). Traced (office 24, `w_future` 2.0): every GO plan's charge was 0; the
    robot's turns on the spot and short plans near people come from the rules around the MPC,
    not from its cost."""
    future_horizon: float = 8.0
    """Seconds from now the future term looks ahead (the expert's 8 s)."""
    future_decay: float = 2.0
    """Seconds: the e-folding time of the future term's weight after `people_horizon`."""
    future_margin: float = 0.3
    """Metres (footprint edge to person edge) the future term keeps (the expert's 0.3)."""
    future_speed: float = 0.3
    """m/s: slower people (standing, fresh tracks) get no future term."""
    future_dt: float = 0.25
    """Seconds between the future term's samples."""
    lattice_hold: int = 0
    """Delta steps of the first command of the lattice samples (a named addition, after the
    privileged expert's search): with it > 0 the first MPPI iteration also tries every (speed,
    yaw rate) of `lattice_speeds` x `lattice_turns` held this long, then kept, straightened,
    stopped or turned back the other way, so "step aside and wait" and a sideways shift are in
    the sample set. 0 (the default) disables it: at 2 (1 s; 161 sequences) on dynanav85 offset 0
    (session 38, `docs/results/dynanav85_epyc/mpc_lattice2.*`) SR / CR / compliance 81.2 / 71.8
    / 85.9 against the defaults' 82.4 / 74.1 / 92.2: compliance 5 episodes lost (three yields
    broken by moving toward a person, two pass-betweens never passed) and 1 won; the CR within
    the 4-5 episodes by which any variant reshuffles an offset."""
    search: str = "mppi"
    """How the planning step chooses its trajectory. "mppi" (the default): MPPI
    (`MPPIPlanner.solve`) inside the planner's rules (turn to face the route, turn to search
    when nothing gains ground, stop on a trajectory the camera cannot vet, wait for people
    ahead). "lattice" (a named addition, after the privileged expert's local planner, which
    reaches CR 35 on dynanav85 knowing what a forward camera has seen; `scripts/
    diag_expert_ladder.py`): every sequence of the lattice (`lattice_hold`, at least 2 Delta
    steps) plus stop, the goal primitives and the warm start is scored once
    (`MPPIPlanner.search`), with the people tier (`people_veto_margin`) and a heading term
    (`w_heading`), and the cheapest feasible one is the plan, whatever it gains: turning on
    the spot, standing (`PlanStatus.WAIT`) and stepping aside are sequences of the lattice,
    not rules. Feasibility keeps the safety veto (every current-map cell below the hard
    threshold, tau by default, is forbidden) and the known-ground rule
    (`unknown_max_range`); nothing feasible stops the robot (`PlanStatus.STOP_INFEASIBLE`,
    then the stuck rotation). "people": the lattice search while a tracked person is within
    `search_people_distance`, MPPI with its rules otherwise. Off by default: measured on
    dynanav85 offset 0 with `people_veto_margin` 0.3 (session 40,
    `docs/results/dynanav85_epyc/mpc_search_*`), SR / CR / compliance / mean exposure (seconds
    with a person within 0.5 m of the footprint, `envs.metrics.EXPOSURE_GAP`): "lattice" 77.6
    / 71.8 / 93.8 (exposure not recorded), with `people_horizon` 5 75.3 / 71.8 / 95.3 / 8.9 s,
    with `w_heading` 0.25 74.1 / 68.2 / 93.8 / 7.9 s; "people" 77.6 / 72.9 / 95.3 / 9.1 s;
    against MPPI's 82.4 / 74.1 / 92.2 / 7.9 s (CR McNemar p 0.48-1.0). Handed every person's
    true state (`scripts/diag_true_people.py`), "lattice" 68.2 / 64.7 / 98.4 / 7.0 s against
    MPPI's 80.0 / 65.9 / 95.3. The privileged `expert_cv`, whose local planner this follows:
    94.1 / 37.6 / 98.4 / 2.7 s. Without the rules around MPPI the robot stays as long near
    people and collides as often: the rules are not what keeps it there. With the navigator's
    slow-down near people off as well (`person_slow_factor` 1.0), "lattice" 84.7 / 71.8 / 89.1
    / 6.3 s, and handed the true people 77.6 / 60.0 / 98.4 / 5.4 s: less exposure, the same
    collision rate with the tracker's people. Session 44 (an AVX-512 machine; offset 0,
    `docs/results/dynanav85_avx512/`), "lattice" with `people_veto_margin` 0.3 and
    `person_slow_factor` 1.0 and a judge answering after 1 Delta without noise, down a ladder of
    privileged diagnostics: the tracker's people 83.5 / 69.4 / 92.2; every person's true state
    at constant velocity 82.4 / 57.6 / 100; the same predicted by the crowd model (which knows
    their routes; `scripts/diag_true_people.py --method=mpc_model_people`) 72.9 / 29.4 / 98.4
    (CR 25.9 with people only), and with the true static map as well 67.1 / 23.5 / 87.5 (22.4
    and 25.9 at offsets 1 and 2, SR 61.2 and 58.8). There MPPI with its rules gives 75.3 / 43.5
    / 96.9, the slow-down near people on 57.6 / 36.5 / 92.2 and the judge's lag of 2-6 Delta
    74.1 / 34.1 / 95.3. The lattice can use a foresight of the crowd that MPPI inside its rules
    cannot; the foresight is what a training-free RECAST lacks."""
    search_people_distance: float = 3.0
    """`search` "people" only: metres from the robot's centre within which a tracked person
    makes the planning step the lattice search's; otherwise it is MPPI's with its rules."""
    w_heading: float = 1.0
    """Lattice search only: metres of cost per radian of the mean, over a rollout's Delta
    steps, of the angle between its heading and the way downhill on the route's cost-to-go
    where it is (toward the goal without a route; `MPPIPlanner._heading_term`)."""
    lattice_speeds: tuple[float, ...] = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0)
    """m/s of the lattice's first commands (clipped to [v_min, v_max])."""
    lattice_turns: int = 7
    """Yaw rates of the lattice's first commands, evenly from -w_max to w_max."""
    w_yield: float = 20.0
    """A yield instruction inside the MPC (`MPPIPlanner.solve(yield_zone=)`, a named addition;
    used with `NavigatorConfig.yield_in_mpc`): w_yield * sum_t max(0, v_t cos(b_t) -
    yield_speed) dt over the first `yield_horizon` seconds, for every predicted person within
    the zone's radius and cone of the rollout's heading (b_t the bearing) who is not walking
    away: moving toward someone the robot yields to costs, moving aside or waiting does not."""
    yield_speed: float = 0.1
    """m/s of speed toward a yielded-to person the yield term allows (the metric's 0.2 less
    slack)."""
    yield_horizon: float = 1.5
    """Seconds of each rollout the yield term checks."""
    person_radius: float = 0.25
    """A person's body radius, m."""
    footprint_radius: float = 0.25
    """Radius of each footprint disc, m (`footprint_offsets`)."""
    num_candidates: int = 10
    """How many of the cheapest feasible samples a solution keeps for pictures (K = 10)."""
    unknown_cost: float = 0.5
    """Cost c of a cell neither map covers (and of points off the grid): moderately costly but
    not forbidden, so the robot may cross its blind zone (the camera sees the ground only from
    ~0.56 m ahead) and turn toward unseen space."""
    unknown_max_range: float = 1.0
    """A rollout whose centre enters unknown ground farther than this from the robot (m) is
    infeasible: the robot never plans far into space no map has seen. Equal to the r_cur
    window's near edge (1 m), so every trajectory reaching the window is on known ground there;
    the blind strip ahead of the robot (the camera sees the ground from ~0.56 m) is nearer.
    At 100 (unknown ground feasible anywhere, at `unknown_cost`) with
    `NavigatorConfig.person_slow_yield_only` (session 41, `docs/results/dynanav85_epyc*/
    mpc_unknown_feasible_slow_yield_only.*`), SR / CR / compliance on dynanav85 offset 0 80.0 /
    67.1 / 93.8 (32.1 s per episode) and offset 1 81.2 / 67.1 / 89.1 (32.6 s), against the
    defaults' 82.4 / 74.1 / 92.2 (33.7 s) and 83.5 / 68.2 / 93.8 (34.2 s): a faster robot, no
    steady CR gain, compliance below 90 at offset 1."""
    known_horizon: float = math.inf
    """Seconds from a rollout's start over which the known-ground rule (`unknown_max_range`)
    holds (a named addition; inf, the default: the whole 5 s rollout). Beyond it a rollout may
    run over unknown ground at `unknown_cost` per cell, as it may within `unknown_max_range`.
    The robot replans every Delta and brakes from v_max in v_max / a_max = 0.67 s, so a plan
    that stays on known ground for its first ~1.2 s can always stop there; the rest of the
    rollout is a guess about ground the camera will have seen by the time the robot gets there.
    With the whole rollout held to known ground, a 5 s rollout at 1 m/s needs 5 m of mapped
    ground along its way: around a corner, past an occluding person or box, only slower
    rollouts are feasible, and the robot's pace might fall. It does not: at 1.5 on dynanav85
    offset 0 (session 41, `docs/results/dynanav85_epyc/mpc_known_horizon15.*`) SR / CR /
    compliance 81.2 / 74.1 / 92.2, mean episode 33.8 s, exposure 8.0 s, against the defaults'
    82.4 / 74.1 / 92.2, 33.7 s, 7.9 s: holding the whole rollout to known ground is not what
    sets the pace."""
    hard_threshold: float | None = None
    """A footprint sample on a *current-map* cell with M_score,cur below this is infeasible.
    None: the selection's tau (0.35 sim), so every feasible rollout also clears the veto."""
    semantic_margin: float = 0.0
    """Metres: a rollout whose footprint centre comes this close to a cell the *map* blocked
    (forbidden terrain, an object hole; not a depth obstacle, which is already inflated by the
    half-width, nor a keep-away zone added after the grid is built) is infeasible, except
    within `semantic_margin_free` of where the robot stands when it stands in the margin (so
    it can leave it). A named addition: the disc centres are checked against 5 cm cells and
    the pure-pursuit controller cuts corners, so the robot's centre grazed forbidden ground by
    0-7 cm in every forbidden-terrain violation on dynanav85 (5 over both offsets at session
    7's defaults). 0, the default: off. At 0.1 on offset 1's 16 forbidden-terrain episodes it
    removed all 4 rug violations (SR 12/16 as before), but on the whole frozen offset 0 SR /
    CR / compliance fell to 67.1 / 69.4 / 81.2 from 70.6 / 69.4 / 89.1 (keep-away violations 2
    -> 6: object holes got the margin too; docs/results/dynanav85/mpc_semantic_margin.md).
    With object holes excluded (`NavigatorConfig.margin_object_clear`, terrain only), on the
    16 forbidden-terrain episodes of each offset, SR / compliant: offset 0 13 / 15 of 16 as
    without it, offset 1 9 / 14 against 12 / 11 (3 rug violations fewer, 3 successes lost)."""
    semantic_margin_free: float = 0.3
    """Metres round the robot's own position where `semantic_margin` does not apply, when the
    robot's centre stands on a margin cell (so it can leave it; the centre lies on a corner of
    four cells, and the one ahead and to the left, the kernel's and grid_sample's pick, is
    read); a robot outside the margin never needs to enter it and gets no free zone (session
    28; before, a robot could creep along a margin's inner edge 0.3 m at a time, each plan's
    first 0.3 m exempt). On the 64 forbidden-terrain episodes of dynanav85 offsets 0-3 with
    `NavigatorConfig.forbidden_margin` 0.1 and `soft_people`, SR / compliant 50 / 63 against
    51 / 63 with the free zone for every start: no measured difference. A margin under one BEV
    cell (0.05 m sim) is none: the dilation works in whole cells. Cells the carried pivot
    blocked get the margin too."""
    escape_slack: float | None = None
    """Metres, or None (off): the escape rule (a named addition, the recovery from inflated
    ground of navigation costmaps). A footprint disc centre that *starts* on a blocked cell
    (the robot grazed an obstacle's inflation, or a person's hole reached it) may stay on
    blocked cells while it leaves them: for the leading run of samples that are still on
    blocked cells, a sample is feasible while its penetration (the distance from its cell to
    the nearest unblocked cell) exceeds the start's by at most this slack; once the disc is
    out, blocked cells are infeasible as always. Without it every rollout of such a robot is
    infeasible (standing still included) and it stops (`STOP_INFEASIBLE`) until the stuck
    rule turns it: at the defaults, one decision in 12 on 24 dynanav85 episodes, 143 of 157
    of them with a disc starting on a blocked cell. Only ground a depth obstacle alone blocks
    may be left this way (`CostGrid.escapable`). Off by default: measured on dynanav85
    offset 0 (session 17) at 0.05, SR / CR / compliance 68.2 / 71.8 / 82.8 against the
    defaults' 68.2 / 72.9 / 90.6 (compliance 5 episodes lost, none won; with every blocked
    cell escapable, the first version: 68.2 / 69.4 / 82.8), `docs/results/dynanav85_epyc/
    mpc_escape_depth.*` and `mpc_escape_all.*`."""
    pivot_hard_threshold: float = 0.05
    """The same on cells only the carried pivot covers. Lower than tau because the pivot's
    M_score carries the heading preference M^H, which is a preference, not a hazard; 0.05 still
    forbids the flat core of an obstacle hole (value 0) and zero-score terrain."""

    # --- depth-lifted obstacle layer ----------------------------------------------------
    depth_min_height: float = 0.08
    """A depth point this far (m) above the ground is an obstacle surface."""
    depth_max_height: float = 1.2
    """Points higher than this (m) overhang the robot and are ignored."""
    depth_margin: float = 0.05
    """Depth obstacles are dilated by the robot half-width (ACMapConfig) plus this margin, m."""
    depth_stride: int = 2
    """Pixel stride of the depth lifting (1: every pixel)."""

    # --- safety and rules ---------------------------------------------------------------
    goal_tolerance: float = 0.25
    """Within this distance of the goal (m) the plan is GOAL_REACHED (stop)."""
    min_progress: float = 0.2
    """A best plan that brings the robot less than this (m) closer to the goal over the horizon
    is a documented failure, STOP_NO_PROGRESS (goal behind a wall or inside an obstacle)."""
    fov_margin_deg: float = -30.0
    """The goal counts as in view when |bearing| <= hfov / 2 - margin (camera hfov from
    ACMapConfig). Outside it the robot rotates in place. Negative: up to 75 degrees off the
    heading with the sim camera's 90, the MPC plans a turning arc instead of a turn on the
    spot (every rollout still stays on known ground beyond `unknown_max_range` and passes the
    veto on what the camera sees). Measured on the frozen dynanav85, SR / CR / compliance: 0
    (the camera's own edge) 61.2 / 72.9 / 75.0, -30 64.7 / 72.9 / 75.0 (session 5, before
    the keep-away and survey changes); most person collisions happened while turning on the
    spot."""
    stuck_rotate_after: int = 4
    """Delta steps a veto or infeasibility stop may last before the robot turns in place to
    look for another way (a stop that persists is a dead end, not a passing hazard)."""
    explore_distance: float = 2.0
    """Farther than this (m) from the goal, a plan that gains no ground turns the robot to
    search instead of stopping; closer, it stops (the goal is unreachable from here)."""
    max_search_delta: int = 16
    """Consecutive search rotations (about one full turn at `rotate_speed`) before the robot
    gives up and stops for `search_cooldown_delta` Delta steps."""
    search_cooldown_delta: int = 10
    search_max_bearing_deg: float = 100.0
    """During a search the MPC keeps planning while the goal is up to this far off the
    heading (instead of turning straight back toward it)."""
    back_off_speed: float = 0.2
    """m/s of the boxed-in recovery reverse (0: never reverse)."""
    back_off_distance: float = 0.3
    """Metres of grid checked behind each footprint disc before backing off."""
    rotate_speed: float = 0.8
    """Yaw rate of a rotate-in-place command, rad/s. At the base's w_max 1.0 (with
    `max_search_delta` 13, still about one turn; session 19, `mpc_rotate1.*`): SR / CR /
    compliance on dynanav85 offset 2 54.1 / 70.6 / 89.1 against 57.6 / 68.2 / 81.2, offset 3
    61.2 / 71.8 / 82.8 against 63.5 / 75.3 / 87.5."""
    zone_turn_depth: float = 0.05
    """Metres a turn on the spot inside a keep-away zone's edge may take a footprint disc
    centre into the zone (`grid.zone_depth`) over the next Delta at `rotate_speed`, for a
    robot no deeper in than that now (a named addition, session 34): less than the
    navigator's `keep_away_surface_margin` (0.1), the room between the zone's edge and the
    instruction's distance. A turn that would go deeper goes the other way; when both would,
    the shallower way. A robot already deeper (a zone that appeared round it) turns as before
    (inf: always), toward its route: restricted there too, it dithered between the two ways
    until the search gave up (office 11 of dynanav85's offset 3). Before it a turn went either
    way: the end discs swing up to 0.2 m, and a robot turning at a zone's edge from Delta to
    Delta ratcheted in (office 16 of offset 8 to 1.50 m of a printer it was told to keep 1.5 m
    from)."""
    rotate_side_radius: float = 2.0
    """Radius (m) of the half-discs left and right of the robot whose mean cost decides the
    rotation side when the goal bearing alone does not."""
    rotate_side_weight: float = 0.5
    """Rotation side rule: side cost = angle to turn / pi + weight * mean cell cost on that side."""
    threat_horizon: float = 0.0
    """Seconds a tracked person is predicted ahead by the threat test (`person_closing_in`;
    0, the default, disables it). While someone walking at the robot would come within
    `threat_gap` of it standing still, the view rule (turn to face the route) and the
    no-progress rule are suspended so the MPC's people term can evade: most person collisions
    happened while the robot rotated in place. Off by default because it did not pay on the
    frozen `dynanav85`: with 2.0 and `memory_vouch` SR 56.5 / CR 71.8 / compliance 73.4,
    without either 61.2 / 72.9 / 75.0 (docs/results/dynanav85/mpc_threat_vouch.md)."""
    threat_gap: float = 0.3
    """Footprint-edge to person-edge distance, m, that counts as a threat."""
    wait_people_distance: float = 0.0
    """Metres (robot centre to a tracked person ahead, |bearing| < `wait_people_deg`): when
    the MPC gains no ground, or its trajectory is too short for the camera to vet, while
    someone is this close ahead, the robot holds still facing them (`PlanStatus.WAIT`, a
    named addition) instead of turning in place to search: the people are what blocks the
    way, and turning takes them out of the 90-degree view. 0 (the default) disables it: at
    2.5 it did not pay on dynanav85 (SR / CR / compliance, offset 0: 58.8 / 77.6 / 75.0 on,
    57.6 / 75.3 / 76.6 off; held-out offset 1: 57.6 / 63.5 / 73.4 on, 57.6 / 65.9 / 78.1
    off). Traced in the hospital, the robot then waits in a doorway the people need too.
    Measured again at 2.0 with session 18's defaults (session 19; `mpc_wait2.*`): offset 2
    57.6 / 75.3 / 85.9 against 57.6 / 68.2 / 81.2, offset 3 61.2 / 74.1 / 84.4 against 63.5 /
    75.3 / 87.5. Measured again at session 49's defaults (session 50, offset 0, `--set
    mpc.wait_people_distance=2.0`, `docs/results/dynanav85_avx512/mpc_wait2.*`): 77.6 / 69.4 /
    90.6, exposure 9.5 s, against 82.4 / 69.4 / 92.2 and 8.1 s (SR 1 won, 5 lost; CR 2 each
    way): waiting facing people keeps the robot among them longer."""
    wait_people_deg: float = 70.0
    wait_back_off: bool = True
    """While waiting, back off (`back_off_speed`, over cells the grid does not block) when a
    person ahead walks at the robot faster than 0.3 m/s: standing in a doorway or a narrow
    aisle, the robot blocks the people who make way for it (they treat it as a wider
    pedestrian) and is walked into by those who ignore it. Off, on the 52 yield episodes of
    dynanav85 offsets 0-3 (session 25, `scripts/eval.py --instruction=yield --set
    mpc.wait_back_off=false`, a scratch run): SR 20 against 18, compliant 46 against 47, with a
    collision 48 either way (offset 3 won 4, offsets 0-1 lost 2)."""
    give_way_after: int = 0
    """Under a yield instruction, Delta steps the robot may stand still (|v| < 0.05 m/s) with a
    tracked person standing (slower than `give_way_speed`) within the yield zone ahead before
    it gives way: it backs off (`back_off_speed`, over cells the grid does not block) for up
    to `give_way_max` Delta steps while they still stand there (a named addition). People who
    see the robot stop for it when it blocks their way, and a robot that yields to them waits
    for them: in a doorway neither moves again (traced: hospital 11 of offset 3, a person
    bound for the room the robot leaves stood 1.5 m from it from t = 20 s to the timeout).
    0 (the default): never. At 4 on the 52 yield episodes of dynanav85 offsets 0-3 (session
    29, `scripts/eval.py --instruction=yield --set mpc.give_way_after=4`, scratch runs): SR
    19, compliant 48, with a collision 47, against 19, 49 and 46 at 0 (2 successes won, 2
    lost); hospital 11 of offset 3 leaves the doorway once the person has passed, then meets
    the next ones in the corridor and still times out."""
    give_way_speed: float = 0.2
    """m/s below which a tracked person counts as standing for `give_way_after`."""
    give_way_max: int = 6
    """Most Delta steps of one give-way back-off (`give_way_after`)."""
    standoff_after: int = 0
    """Without a yield instruction, Delta steps the robot may stand still (|v| < 0.05 m/s,
    turning on the spot included) with a tracked person standing (slower than
    `give_way_speed`) within `standoff_distance` of it and `standoff_deg` of its heading
    before it gives way as `give_way_after` does: it backs off for up to `standoff_max`
    Delta steps while they still stand there (a named addition, session 47). Traced in
    dynanav85's hospital (8 of offset 0): people bound for the robot's start room stop
    1.2-1.5 m outside its door for the robot, which stands in the doorway and plans to wait
    for them, 30 s, until one who ignores it walks into it; at 4 it backs off at 28 s and is
    out of the door at 35 s. 0 (the default): never. It did not pay on dynanav85 offset 0
    (`scripts/eval.py --method=mpc --set mpc.standoff_after=4`, scratch runs on the AVX-512
    machine): SR / CR / compliance 84.7 / 72.9 / 93.8 against the defaults' 84.7 / 72.9 /
    92.2 (8 episodes change a time or path, no success or collision changes); with
    `standoff_after=2`, `standoff_deg=90`, `standoff_max=8`, 84.7 / 74.1 / 93.8 (SR 1 won, 1
    lost; CR 1 worse). The standoff is rare; most first collisions come before it."""
    standoff_distance: float = 2.0
    """Metres (robot centre to the person's) of the `standoff_after` test."""
    standoff_deg: float = 60.0
    """Degrees either side of the heading of the `standoff_after` test."""
    standoff_max: int = 6
    """Most Delta steps of one standoff back-off (`standoff_after`)."""
    wait_max_delta: int = 8
    """Consecutive WAIT Delta steps before the search rotations resume (until the next GO)."""
    memory_vouch: bool = True
    """True (default): a short trajectory no current-frame sample vouches for may still go
    when the route memory observed every sample as free ground (`RouteTarget.free`); False:
    it always turns. "Short trajectory with no sample in view" was the commonest reason to
    turn in place (12% of all decisions on a 22-episode subset; in the hospital 22%, turning
    or, with WAIT on, waiting).
    Measured on dynanav85 with every other session-6 default, SR / CR / compliance, offset
    0: on 65.9 / 68.2 / 85.9, off 60.0 / 65.9 / 78.1; held-out offset 1: on 63.5 / 62.4 /
    76.6, off 62.4 / 62.4 / 78.1 (session 4 measured it only together with `threat_horizon`,
    above)."""

    # --- waypoint controller ------------------------------------------------------------
    tracker: str = "trajectory"
    """How GO plans become (v, w): "trajectory" (the default since session 17), the MPC's own
    dense rollout as the reference (a choice of this package; the paper does not say how
    its waypoints are tracked): the command is the rollout's (v, w) at the robot's nearest
    reference point, with Kanayama's feedback on the pose error there (`track_gains`). The
    rollout integrates the base's own rate-limited dynamics, so on an unperturbed step the
    robot drives exactly the path the MPC checked against the grid. "pursuit": pure pursuit
    on the waypoints (the parameters below, the default until session 16), which cuts the
    corners of that path by up to its lookahead. Measured on dynanav85, SR / CR / compliance,
    trajectory against pursuit: offset 0 71.8 / 69.4 / 84.4 against 68.2 / 72.9 / 90.6,
    offset 1 72.9 / 65.9 / 90.6 against 69.4 / 58.8 / 85.9, offset 2 57.6 / 69.4 / 82.8
    against 52.9 / 77.6 / 84.4 (SR 25 episodes won and 15 lost; contacts with static
    obstacles 42 -> 15, 37 -> 17 and 36 -> 8 events at offsets 0, 1 and 2)."""
    track_gains: tuple[float, float, float] = (1.0, 4.0, 2.0)
    """(k_x 1/s, k_y 1/m^2, k_theta 1/m) of the trajectory tracker's feedback: v = v_r cos
    e_theta + k_x e_x, w = w_r + v_r (k_y e_y + k_theta sin e_theta), errors of the reference
    pose in the robot's frame."""
    lookahead_min: float = 0.4
    """Pure-pursuit lookahead L = clamp(lookahead_min + lookahead_gain * v, min, max), m."""
    lookahead_max: float = 1.2
    lookahead_gain: float = 0.6
    """s: lookahead growth with speed."""
    brake_decel: float = 0.75
    """Deceleration (m/s^2) of the end-of-trajectory slow-down, v <= sqrt(2 b s_remaining)."""
    turn_in_place_deg: float = 60.0
    """When the lookahead point lies more than this off the heading, turn on the spot."""
    k_turn: float = 1.5
    """Gain (1/s) of the heading correction used at low speed or when turning in place."""
    stop_distance: float = 0.05
    """Less than this (m) of trajectory left: command zero speed."""

    # --- watchdog -----------------------------------------------------------------------
    max_frame_age: float = 0.5
    """Newest camera frame older than this (s, 5 env steps) -> STOP."""
    max_odom_age: float = 0.3
    """Newest odometry older than this (s, 3 env steps) -> STOP."""

    @property
    def steps(self) -> int:
        """Internal integration steps over the horizon."""
        return self.horizon * self.substeps

    @property
    def dt(self) -> float:
        """Internal integration step, s."""
        return self.delta / self.substeps

    def __post_init__(self) -> None:
        checks = [
            (self.v_max > 0, "v_max must be > 0"),
            (
                self.search in ("mppi", "lattice", "people"),
                f"search: mppi, lattice or people, got {self.search!r}",
            ),
            (self.search_people_distance >= 0, "search_people_distance must be >= 0"),
            (
                0 <= self.people_fan_deg <= 90 and self.people_fan_speed >= 0,
                "people_fan_deg must be in [0, 90] and people_fan_speed >= 0",
            ),
            (0 <= self.people_pass_side < float("inf"), "people_pass_side must be a finite distance >= 0"),
            (0 <= self.w_heading < float("inf"), "w_heading must be a finite weight >= 0"),
            (self.lattice_hold >= 0 and self.lattice_turns >= 1, "lattice_hold >= 0, lattice_turns >= 1"),
            (
                self.people_veto_margin >= 0 and self.w_people_veto >= 0,
                "people_veto_margin and w_people_veto must be >= 0",
            ),
            (self.v_min <= 0 <= self.v_max, "v_min <= 0 <= v_max required"),
            (self.w_max > 0, "w_max must be > 0"),
            (self.a_max > 0 and self.alpha_max > 0, "acceleration limits must be > 0"),
            (self.delta > 0 and self.control_dt > 0, "delta and control_dt must be > 0"),
            (self.horizon >= 1 and self.substeps >= 1, "horizon and substeps must be >= 1"),
            (self.num_samples >= 16, "num_samples must be >= 16"),
            (self.iterations >= 1, "iterations must be >= 1"),
            (self.sigma_v >= 0 and self.sigma_w >= 0, "noise std must be >= 0"),
            (0 < self.sigma_decay <= 1, "sigma_decay must be in (0, 1]"),
            (0 <= self.noise_beta < 1, "noise_beta must be in [0, 1)"),
            (self.temperature > 0, "temperature must be > 0"),
            (0 <= self.unknown_cost <= 1, "unknown_cost must be in [0, 1]"),
            (0 <= self.w_traffic < float("inf"), "w_traffic must be a finite weight >= 0"),
            (0 <= self.w_future < float("inf"), "w_future must be a finite weight >= 0"),
            (
                self.people_horizon < self.future_horizon < float("inf"),
                "future_horizon must be a finite time > people_horizon seconds",
            ),
            (0 < self.future_decay < float("inf"), "future_decay must be a finite time > 0 s"),
            (0 < self.future_dt < float("inf"), "future_dt must be a finite time > 0 s"),
            (0 <= self.future_margin < float("inf"), "future_margin must be a finite distance >= 0 m"),
            (0 <= self.future_speed < float("inf"), "future_speed must be a finite speed >= 0"),
            (
                0 < self.traffic_tail <= self.horizon * self.delta,
                "traffic_tail must be in (0, horizon * delta] seconds",
            ),
            (self.unknown_max_range >= 0, "unknown_max_range must be >= 0"),
            (self.known_horizon > 0, "known_horizon must be > 0 s (inf: the whole rollout)"),
            (self.semantic_margin >= 0, "semantic_margin must be >= 0"),
            (self.semantic_margin_free >= 0, "semantic_margin_free must be >= 0"),
            (self.escape_slack is None or self.escape_slack >= 0, "escape_slack must be None or >= 0"),
            (0.0 in self.footprint_offsets, "footprint_offsets must contain 0 (the body centre)"),
            (self.depth_min_height < self.depth_max_height, "depth_min_height < depth_max_height"),
            (self.depth_stride >= 1, "depth_stride must be >= 1"),
            (0 < self.rotate_speed <= self.w_max, "rotate_speed must be in (0, w_max]"),
            (self.zone_turn_depth >= 0, "zone_turn_depth must be >= 0"),
            (self.wait_people_distance >= 0, "wait_people_distance must be >= 0"),
            (self.clearance >= 0 and self.w_clearance >= 0, "clearance and w_clearance must be >= 0"),
            (self.wait_max_delta >= 0, "wait_max_delta must be >= 0"),
            (
                self.give_way_after >= 0 and self.give_way_max >= 0,
                "give_way_after and give_way_max must be >= 0",
            ),
            (
                self.standoff_after >= 0 and self.standoff_max >= 0,
                "standoff_after and standoff_max must be >= 0",
            ),
            (
                self.standoff_distance > 0 and 0 < self.standoff_deg <= 180,
                "standoff_distance must be > 0 m and standoff_deg in (0, 180]",
            ),
            (
                0 < self.give_way_speed < float("inf"),
                "give_way_speed must be > 0 m/s",
            ),
            (0 < self.lookahead_min <= self.lookahead_max, "0 < lookahead_min <= lookahead_max"),
            (self.brake_decel > 0, "brake_decel must be > 0"),
            (self.tracker in ("pursuit", "trajectory"), f"tracker: pursuit or trajectory, {self.tracker!r}"),
            (len(self.track_gains) == 3 and min(self.track_gains) >= 0, "track_gains: 3 gains >= 0"),
            (self.max_frame_age > 0 and self.max_odom_age > 0, "watchdog limits must be > 0"),
        ]
        for ok, msg in checks:
            if not ok:
                raise ValueError(f"MPCConfig: {msg}")
