"""A reactive people guard at the base's command rate (a named addition to the method).

The paper's planner decides every Delta = 0.5 s against a map in which people are holes where
the last frame saw them. Measured on `dynanav85` (RECAST-MPC at the session-6 defaults, offset
0): 119 of the 154 collisions with people happened while the robot stood or crept (below
0.1 m/s), 142 with the person walking at it, and in 86 the person had been tracked less than
0.5 s before; nearly all of them (137) by people who ignore the robot. The MPC's people term
keeps its *plan* away from people, but between two decisions, while turning on the spot,
stopping or backing off, nothing checks the command against where the tracked people walk.

`guard_command` does, every control tick (0.1 s): it rolls the command the controller is
about to send out for `hold` seconds (then a stop) and predicts every tracked person at
constant velocity over `horizon` seconds. When some footprint disc would come within
`margin` of a person, it rolls out a small lattice of escape commands the same way
(`speeds` x `turn_rates`, each held and then stopped, under the base's acceleration
limits, in the spirit of a dynamic-window search) and sends the one with the least
time-discounted intrusion,

    J = sum_t e^(-t / decay) max(0, margin - gap_t) dt,

where gap_t is the footprint-edge to person-edge distance, among the commands that do not
put a footprint disc on more blocked grid cells than standing still would; ties go to the
command closest to the controller's. It never reads simulator truth: the people are the
runtime's tracks (`recast_policy.runtime.people`), the static world is the last decision's
cost grid, carried by odometry (`RecastMPCNavigator._guard_blocked`).

**Off by default (`GuardConfig.enabled`): it did not pay.** Measured on the frozen
`dynanav85` (offset 0) with tracks updated every control tick (`NavigatorConfig.
track_every_step`), against session 6's defaults (before `keep_away_surface`), SR / CR / compliance
65.9 / 68.2 / 85.9 and 154
collisions with people:

* the first version, on every command, escapes held and stopped, static test on the MPC
  grid's blocked cells only: 64.7 / 65.9 / 75.0, 131 collisions with people;
* this version on every command (`still_speed` infinite): 63.5 / 72.9 / 76.6, 150;
* this version only below `still_speed` 0.15 m/s (the default when enabled): 63.5 / 68.2 /
  75.0, 137.

Measured again at session 10's defaults (`--set guard.enabled=true --set track_every_step=true`,
docs/results/dynanav85/mpc_guard_track.*): 65.9 / 67.1 / 82.8 against 69.4 / 71.8 / 90.6, 138
collisions with people against 162 (paired: SR 4 episodes won, 7 lost; CR 8 better, 4 worse,
McNemar p = 0.39; compliance 2 won, 7 lost).

Measured with every person's true state in place of the tracks (session 38, the guard on
every command: `python scripts/diag_true_people.py --method=mpc_true_people --suite=dynanav85
--workers=2 --set guard.enabled=true --set guard.still_speed=1e9`,
`docs/results/dynanav85_epyc/mpc_true_people_guard_all.*`): 74.1 / 58.8 / 90.6 against the
true people's 80.0 / 65.9 / 95.3 without it, so even perfectly known people leave it far from
the privileged expert's 37.6.

It lowers the number of collisions with people by 10-15% but not the share of episodes with
one, and its escapes cost compliance: onto forbidden terrain beside or behind the robot that
no grid cell holds, toward people a yield instruction gives way to (capped since), and past
keep-away objects by a few centimetres. In the traces it acts when the person is 1-2 m away,
and a unicycle base standing still cannot clear a person walking at it at 1 m/s from there:
its escapes are mostly a reverse at 0.3 m/s. The scenario test
(`test_the_people_guard_gets_out_of_the_way_of_someone_walking_at_the_robot`) shows what it
does do: a head-on walker on open ground.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["GuardConfig", "GuardResult", "guard_command"]


@dataclass(frozen=True)
class GuardConfig:
    """Settings of the reactive people guard (`guard_command`)."""

    enabled: bool = False
    """Off by default: it did not pay on the frozen dynanav85 (see the module docstring)."""
    horizon: float = 3.0
    """Seconds the people and the commands are predicted ahead."""
    hold: float = 1.5
    """Seconds a command (the controller's or an escape) is held before the rollout stops."""
    margin: float = 0.3
    """Footprint-edge to person-edge distance (m) the guard keeps: the metric's 0.2 m plus slack."""
    hold_turn: float = 0.8
    """Seconds a turning escape is held before it straightens at its speed (the second half
    of the lattice)."""
    decay: float = 1.5
    """Seconds: intrusions are weighted by e^(-t / decay) (the near future is the surer one)."""
    speeds: tuple[float, ...] = (-0.3, 0.0, 0.3, 0.6, 1.0)
    """m/s of the escape commands (negative: reverse)."""
    turn_rates: tuple[float, ...] = (-1.0, -0.5, 0.0, 0.5, 1.0)
    """rad/s of the escape commands."""
    person_clear: float = 0.8
    """Metres: blocked grid cells this close to a tracked person's position at the decision are
    the person's own M^C hole, not a static obstacle, for the guard's feasibility test."""
    still_speed: float = 0.15
    """The guard acts only while the controller's command is slower than this (m/s): turning
    on the spot, stopped, backing off or creeping, when the MPC's people term no longer moves
    the robot (119 of the 154 collisions with people happened below 0.1 m/s). Infinite: on
    every command."""
    cost_block: float = 0.9
    """Grid cells costing at least this (1 - M_score / gamma) also count as blocked for the
    escapes (the runtime's `_guard_blocked`): forbidden terrain and keep-away skirts."""
    min_gain: float = 1e-3
    """The escape must lower J by at least this much to replace the controller's command."""
    w_deviation: float = 1e-3
    """Tie-break weight of |dv| + 0.3 |dw| from the controller's command."""

    def __post_init__(self) -> None:
        checks = (
            (self.horizon > 0, "horizon must be > 0"),
            (0 < self.hold <= self.horizon, "hold must be in (0, horizon]"),
            (self.margin >= 0, "margin must be >= 0"),
            (self.decay > 0, "decay must be > 0"),
            (len(self.speeds) > 0 and len(self.turn_rates) > 0, "speeds and turn_rates must not be empty"),
            (self.person_clear >= 0, "person_clear must be >= 0"),
        )
        for ok, msg in checks:
            if not ok:
                raise ValueError(f"GuardConfig: {msg}")


@dataclass(frozen=True)
class GuardResult:
    """The guarded command and why."""

    v: float
    w: float
    intervened: bool
    intrusion_nominal: float
    """J of the controller's command (0: no predicted intrusion)."""
    intrusion: float
    """J of the command sent."""


def rollout_commands(
    commands: np.ndarray,
    v0: float,
    w0: float,
    dt: float,
    steps: int,
    hold_steps: int | np.ndarray,
    a_max: float,
    alpha_max: float,
    then: np.ndarray | None = None,
) -> np.ndarray:
    """(N, steps, 3) body-frame (x, y, theta) after each tick of N (v, w) commands (N, 2),
    each approached from (v0, w0) under the acceleration limits, held for `hold_steps` ticks
    (one for all, or (N,)), then followed by `then` (N, 2) (default: a stop, (0, 0)) under
    the same limits."""
    cmd = np.asarray(commands, float).reshape(-1, 2)
    n = len(cmd)
    after = np.zeros_like(cmd) if then is None else np.asarray(then, float).reshape(n, 2)
    hold = np.broadcast_to(np.asarray(hold_steps), (n,))[:, None]
    state = np.tile(np.array([v0, w0], float), (n, 1))
    lim = np.array([a_max * dt, alpha_max * dt])
    x = np.zeros(n)
    y = np.zeros(n)
    th = np.zeros(n)
    out = np.empty((n, steps, 3))
    for k in range(steps):
        target = np.where(k < hold, cmd, after)
        state = state + np.clip(target - state, -lim, lim)
        mid = th + 0.5 * state[:, 1] * dt
        x = x + state[:, 0] * dt * np.cos(mid)
        y = y + state[:, 0] * dt * np.sin(mid)
        th = th + state[:, 1] * dt
        out[:, k, 0], out[:, k, 1], out[:, k, 2] = x, y, th
    return out


def intrusion_cost(
    states: np.ndarray,
    people: np.ndarray,
    dt: float,
    offsets: tuple[float, ...],
    footprint_radius: float,
    person_radius: float,
    margin: float,
    decay: float,
) -> np.ndarray:
    """(N,) J = sum_t e^(-t / decay) max(0, margin - gap_t) dt of rollouts `states` (N, T, 3)
    against people (P, 4) body-frame (x, y, vx, vy) predicted at constant velocity; gap_t is
    the smallest footprint-edge to person-edge distance at tick t (t = dt, 2 dt, ...)."""
    n, steps, _ = states.shape
    if len(people) == 0:
        return np.zeros(n)
    t = dt * np.arange(1, steps + 1)
    px = people[:, 0][None] + people[:, 2][None] * t[:, None]  # (T, P)
    py = people[:, 1][None] + people[:, 3][None] * t[:, None]
    off = np.asarray(offsets, float)
    fx = states[..., 0, None] + off * np.cos(states[..., 2, None])  # (N, T, F)
    fy = states[..., 1, None] + off * np.sin(states[..., 2, None])
    d = np.hypot(fx[..., None] - px[None, :, None, :], fy[..., None] - py[None, :, None, :])  # (N,T,F,P)
    gap = d.min(axis=(2, 3)) - footprint_radius - person_radius  # (N, T)
    return (np.exp(-t / decay)[None] * np.clip(margin - gap, 0.0, None)).sum(1) * dt


def blocked_hits(
    states: np.ndarray,
    blocked: np.ndarray,
    pose_grid_cur: np.ndarray,
    x_min: float,
    y_min: float,
    resolution: float,
    offsets: tuple[float, ...],
) -> np.ndarray:
    """(N,) number of (tick, footprint disc) pairs of rollouts `states` (N, T, 3), body frame
    now, whose disc centre lies on a blocked cell of `blocked` (nx, ny), a grid in another body
    frame (the last decision's) in which the robot's current pose is `pose_grid_cur` (x, y,
    theta). Cells outside the grid count as free."""
    c, s = math.cos(pose_grid_cur[2]), math.sin(pose_grid_cur[2])
    off = np.asarray(offsets, float)
    fx = states[..., 0, None] + off * np.cos(states[..., 2, None])
    fy = states[..., 1, None] + off * np.sin(states[..., 2, None])
    gx = pose_grid_cur[0] + c * fx - s * fy
    gy = pose_grid_cur[1] + s * fx + c * fy
    i = np.floor((gx - x_min) / resolution).astype(np.int64)
    j = np.floor((gy - y_min) / resolution).astype(np.int64)
    nx, ny = blocked.shape
    inside = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
    hit = np.zeros(i.shape, bool)
    hit[inside] = blocked[i[inside], j[inside]]
    return hit.sum(axis=(1, 2))


def guard_command(
    nominal: tuple[float, float],
    v0: float,
    w0: float,
    people: np.ndarray,
    cfg: GuardConfig,
    *,
    dt: float,
    a_max: float,
    alpha_max: float,
    v_limits: tuple[float, float],
    w_max: float,
    offsets: tuple[float, ...],
    footprint_radius: float,
    person_radius: float,
    blocked: np.ndarray | Callable[[], np.ndarray] | None = None,
    pose_grid_cur: np.ndarray | None = None,
    grid_origin: tuple[float, float] = (0.0, 0.0),
    resolution: float = 0.05,
) -> GuardResult:
    """The command to send this tick: the controller's `nominal` (v, w) unless a tracked person
    (P, 4) body frame now (x, y, vx, vy) would come within `cfg.margin` of the footprint and an
    escape command intrudes less (module docstring). `v0`, `w0` are the base's measured speed
    and yaw rate; `blocked` (nx, ny) is the static feasibility grid, or a function that builds
    it (called only when an escape is needed; None: no static test), `pose_grid_cur` the
    current pose in its frame, `grid_origin` its (x_min, y_min)."""
    people = np.asarray(people, float)
    if people.ndim != 2 or people.shape[1] != 4 or not np.isfinite(people).all():
        raise ValueError(f"people must be finite (P, 4) (x, y, vx, vy), got shape {people.shape}")
    v_n, w_n = float(nominal[0]), float(nominal[1])
    if not cfg.enabled or len(people) == 0 or abs(v_n) >= cfg.still_speed:
        return GuardResult(v_n, w_n, False, 0.0, 0.0)
    steps = max(1, round(cfg.horizon / dt))
    hold = max(1, round(cfg.hold / dt))
    lo, hi = v_limits
    lattice = np.array(
        [(min(max(v, lo), hi), min(max(w, -w_max), w_max)) for v in cfg.speeds for w in cfg.turn_rates]
    )
    # Each escape is held and then stopped, or (turning ones, hold_turn s) straightened at its
    # speed: "turn aside, then drive out of the way" is a plan the lattice can find.
    turning = lattice[(lattice[:, 1] != 0) & (lattice[:, 0] != 0)]
    cmds = np.concatenate([np.array([[v_n, w_n], [0.0, 0.0]]), lattice, turning])
    then = np.zeros_like(cmds)
    then[len(cmds) - len(turning) :, 0] = turning[:, 0]
    hold_steps = np.full(len(cmds), hold)
    hold_steps[len(cmds) - len(turning) :] = max(1, round(cfg.hold_turn / dt))
    states = rollout_commands(cmds, v0, w0, dt, steps, hold_steps, a_max, alpha_max, then)
    cost = intrusion_cost(states, people, dt, offsets, footprint_radius, person_radius, cfg.margin, cfg.decay)
    if cost[0] <= 0.0:
        return GuardResult(v_n, w_n, False, 0.0, 0.0)
    ok = np.ones(len(cmds), bool)
    if callable(blocked):
        blocked = blocked()
    if blocked is not None and pose_grid_cur is not None and blocked.any():
        hits = blocked_hits(states, blocked, pose_grid_cur, *grid_origin, resolution, offsets)
        ok = hits <= hits[1]  # no worse than standing still
        ok[0] = True  # the controller's own command stays a fallback
    dev = np.abs(cmds[:, 0] - v_n) + 0.3 * np.abs(cmds[:, 1] - w_n)
    score = np.where(ok, cost + cfg.w_deviation * dev, np.inf)
    best = int(np.argmin(score))
    if best == 0 or cost[best] > cost[0] - cfg.min_gain:
        return GuardResult(v_n, w_n, False, float(cost[0]), float(cost[0]))
    # The base takes the first tick of the escape, under the same limits the rollout used.
    v = v0 + min(max(float(cmds[best, 0]) - v0, -a_max * dt), a_max * dt)
    w = w0 + min(max(float(cmds[best, 1]) - w0, -alpha_max * dt), alpha_max * dt)
    return GuardResult(v, w, True, float(cost[0]), float(cost[best]))
