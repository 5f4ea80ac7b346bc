"""Sampling MPC (MPPI) over unicycle rollouts on the BEV cost grid (Section III-C, training-free).

Each call samples N command sequences (v, w) over H steps of Delta around the warm-started
mean, rolls them out under the limits (`unicycle_rollout`), costs them and refines the mean by
exponentially weighted averaging (MPPI, temperature lambda), `iterations` times with shrinking
noise. The cost of a rollout (every term O(1), see `MPCConfig`):

    J = w_goal [(d_H - d_0) + w_goal_path mean_h (d_h - d_0)] / (v_max H Delta)   goal progress
      + w_map mean_t c(p_t)                                                        map cost
      + w_smooth mean_h [(du_v / a_max Delta)^2 + (du_w / alpha_max Delta)^2]       smoothness
      + w_turn mean_t (w_t / w_max)^2                                              turn effort
      + w_clearance mean_(f,t) max(0, 1 - d_f(p_t) / clearance)                  wall clearance

plus, with tracked people (`solve(people=)`, a named addition), their constant-velocity
predictions' intrusion cost (`MPPIPlanner._people_term`), with d_h the distance of waypoint h
to the goal (body frame, possibly beyond the grid; with a route field, `solve(field=)`, its
cost-to-go instead) and
c = 1 - clamp(M_score / gamma, 0, 1) the cell cost (`CostGrid.cell_cost`). A rollout is
infeasible, whatever its cost, when any footprint disc centre at any internal step (0.1 m
apart at full speed, i.e. already densified) touches a blocked cell, or when its centre
enters unknown ground farther than `unknown_max_range` from the robot within the first
`known_horizon` seconds (the whole rollout by default). Infeasible samples get
zero weight. The returned trajectory is the lowest-cost feasible one among every sample drawn
and the final weighted mean (an average of feasible rollouts around an obstacle on both sides
can itself be infeasible, so the mean is used only when it is feasible and better).

Every call starts from the previous solution shifted by one Delta (the runtime calls it every
Delta) and always also tries a few fixed primitives (stop, constant arcs at two speeds, and
"turn toward the goal, then hold its bearing"), so a safe stop is always in the sample set.
The noise is AR(1)-correlated across the H steps (`noise_beta`), so samples are sustained
turns rather than jitter. A seeded `torch.Generator` makes the planner deterministic.

Two named additions, both off by default (measured in `MPCConfig`): a hard people tier
(`MPCConfig.people_veto_margin`: samples that come within the margin of a predicted person
count only when none keeps it, `MPPIPlanner._rank`) and a lattice of two-segment commands
tried in the first iteration (`MPCConfig.lattice_hold`), both after the privileged expert's
local planner (`envs.methods.expert`).

The cost above is evaluated by a compiled loop (`recast_policy.planning.kernel.
evaluate_rollouts`, one pass over samples and steps); `MPPIPlanner._evaluate_reference`
writes the same cost as torch operations, the specification the kernel is tested against and
the path for commands that need gradients. The two agree up to float rounding.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np
import torch
import torch.nn.functional as F
from scipy.ndimage import distance_transform_edt

from recast_policy.acmap._checks import check_finite
from recast_policy.acmap.config import BEVConfig
from recast_policy.planning.config import MPCConfig
from recast_policy.planning.grid import CostGrid
from recast_policy.planning.kernel import TERM_NAMES, evaluate_rollouts
from recast_policy.planning.rollout import Rollout, clip_controls, unicycle_rollout
from recast_policy.planning.route import proximity

__all__ = ["MPCSolution", "MPPIPlanner", "as_goal", "fan_people", "future_term", "oncoming_people"]

logger = logging.getLogger(__name__)


def as_goal(goal: object) -> torch.Tensor:
    """A body-frame goal (x, y) in metres as a float32 tensor (2,); ValueError if malformed."""
    g = torch.as_tensor(goal, dtype=torch.float32).reshape(-1)
    if g.shape != (2,):
        raise ValueError(f"goal must be (x, y), got shape {tuple(torch.as_tensor(goal).shape)}")
    check_finite(g, "goal")
    return g


@dataclass(frozen=True)
class MPCSolution:
    """The MPC's answer for one call.

    Attributes:
        controls: (H, 2) commanded (v, w) per Delta step (m/s, rad/s).
        waypoints: (H, 2) body-frame positions at the end of each Delta step, metres.
        path: (T, 2) the dense rollout (every internal step) of the chosen sequence.
        cost: its total cost J (inf when nothing is feasible).
        feasible: whether the chosen sequence is feasible.
        n_feasible: feasible samples in the last iteration.
        n_samples: samples per iteration.
        progress: d_0 - d_H, metres of goal distance the trajectory gains.
        terms: the cost terms of the chosen sequence.
        candidates: the cheapest feasible sampled alternatives (see the field).
    """

    controls: torch.Tensor
    waypoints: torch.Tensor
    path: torch.Tensor
    cost: float
    feasible: bool
    n_feasible: int
    n_samples: int
    progress: float
    terms: dict[str, float] = field(default_factory=dict)
    candidates: torch.Tensor | None = None
    """(K, H, 2) waypoints of the K cheapest feasible samples of the last iteration that had
    any (for pictures: the alternatives the MPC weighed)."""
    heading: torch.Tensor | None = None
    """(T,) the dense rollout's heading (rad) at every internal step, beside `path`."""
    velocity: torch.Tensor | None = None
    """(T, 2) the dense rollout's (v, w) at the end of every internal step: with `path` and
    `heading` the reference a trajectory tracker follows (`MPCConfig.tracker`)."""


_NO_FIELD = np.zeros((0, 0), np.float32)
"""The kernel's stand-in for "no route field" (the crow's-flight goal distance)."""


def fan_people(people: torch.Tensor, fan_deg: float, min_speed: float) -> torch.Tensor:
    """(P + 2W, 4) people (x, y, vx, vy) followed by two copies of each of the W walkers
    (speed > `min_speed`), their velocity turned by +`fan_deg` and -`fan_deg` degrees
    (`MPCConfig.people_fan_deg`); batched over the people, P = 0 allowed."""
    walk = torch.linalg.norm(people[:, 2:4], dim=1) > min_speed
    w = people[walk]
    a = math.radians(fan_deg)
    out = [people]
    for ang in (a, -a):
        c, s = math.cos(ang), math.sin(ang)
        turned = w.clone()
        turned[:, 2] = c * w[:, 2] - s * w[:, 3]
        turned[:, 3] = s * w[:, 2] + c * w[:, 3]
        out.append(turned)
    return torch.cat(out, 0)


def oncoming_people(people: torch.Tensor, side: float, min_speed: float) -> torch.Tensor:
    """(P + K, 4) body-frame people (x, y, vx, vy) followed by a copy of each of the K walking
    at the robot (ahead of it, walking toward it faster than `min_speed`, within 45 degrees of
    head-on: -vx > max(min_speed, |vy|)) moved `side` m to +y, the robot's left of them
    (`MPCConfig.people_pass_side`)."""
    at = (people[:, 0] > 0) & (-people[:, 2] > torch.clamp(people[:, 3].abs(), min=min_speed))
    beside = people[at].clone()
    beside[:, 1] += side
    return torch.cat([people, beside], 0)


def _escape_bound(slack: float | None) -> float:
    """The escape rule's allowed growth of penetration (m): the slack plus 10 um, so a
    penetration equal to the start's plus the slack passes whatever the float rounding (the
    penetrations are float32 multiples of the cell size)."""
    return -1.0 if slack is None else slack + 1e-5


# Flag channel of the lookup table; 0 is what grid_sample pads with off the grid.
_FREE, _UNKNOWN, _BLOCKED = 1.0, 2.0, 3.0


def _lookup_table(grid: CostGrid, unknown_cost: float, clearance: float = 0.0) -> torch.Tensor:
    """(1, C, nx, ny): channel 0 the cell cost, channel 1 the flag (_FREE, _UNKNOWN, _BLOCKED),
    channel 2 the proximity max(0, 1 - d / clearance) at distance d (m) from the nearest
    blocked cell (all zero when `clearance` is 0 or nothing is blocked) and, only when the
    grid has a margin (`CostGrid.margin`), channel 3: 1 on its cells, else 0."""
    if grid.score.shape[0] != 1:
        raise ValueError(f"the planner takes one grid (B = 1), got batch {grid.score.shape[0]}")
    blocked = grid.blocked[0]
    flag = torch.where(grid.known[0], _FREE, _UNKNOWN)
    flag = torch.where(blocked, _BLOCKED, flag)
    prox = torch.from_numpy(proximity(~blocked.numpy(), grid.bev.resolution, clearance).astype(np.float32))
    channels = [grid.cell_cost(unknown_cost)[0], flag, prox]
    if grid.margin is not None:
        channels.append(grid.margin[0].to(torch.float32))
    return torch.stack(channels)[None]


def _penetration(
    tab: torch.Tensor, grid: CostGrid, offsets: torch.Tensor, slack: float | None
) -> torch.Tensor | None:
    """(nx, ny) float32 for the escape rule (`MPCConfig.escape_slack`): on every escapable
    blocked cell (`CostGrid.escapable`: a depth obstacle's) the distance (m) from its centre
    to the nearest unblocked cell's centre, inf on the other blocked cells (never left that
    way), 0 elsewhere. None when the rule is off or no footprint disc (body-frame `offsets`
    along x, read in the lookup table `tab` as the rollouts read it) starts on an escapable
    cell: the rule changes nothing then."""
    if slack is None or grid.escapable is None:
        return None
    zero = torch.zeros_like(offsets)
    _, flag, *_ = _sample(tab, grid.bev, offsets, zero)
    if not bool((flag > 2.5).any()):
        return None
    blocked = grid.blocked[0].numpy()
    depth = (distance_transform_edt(blocked) * grid.bev.resolution).astype(np.float32)
    depth[blocked & ~grid.escapable[0].numpy()] = np.inf
    depth_t = torch.from_numpy(depth)
    if not bool(torch.isfinite(_sample(depth_t[None, None], grid.bev, offsets, zero)[0][flag > 2.5]).any()):
        return None
    return depth_t


def _sample(
    table: torch.Tensor, bev: BEVConfig, x: torch.Tensor, y: torch.Tensor
) -> tuple[torch.Tensor, ...]:
    """Nearest-cell values of every channel of `table` (cost, flag, proximity and the margin
    when there is one) at metric points with coordinates x, y (any shape, equal).

    Off the grid the flag is 0. grid_sample (nearest, align_corners=False) reads the cell
    whose extent holds the point, the same cell as `bev_lookup`'s floor (up to ties on exact
    cell borders), in one kernel for all points.
    """
    col = (y - bev.y_min) * (2.0 / (bev.ny * bev.resolution)) - 1.0
    row = (x - bev.x_min) * (2.0 / (bev.nx * bev.resolution)) - 1.0
    g = torch.stack([col.reshape(-1), row.reshape(-1)], dim=-1)[None, :, None, :]
    out = F.grid_sample(table, g, mode="nearest", padding_mode="zeros", align_corners=False)
    return tuple(out[0, k, :, 0].view(x.shape) for k in range(table.shape[1]))


def _check_field(field: torch.Tensor | None, bev: BEVConfig, name: str = "field") -> torch.Tensor | None:
    if field is None:
        return None
    f = torch.as_tensor(field, dtype=torch.float32)
    if tuple(f.shape) != (bev.nx, bev.ny):
        raise ValueError(f"{name} must have shape {(bev.nx, bev.ny)}, got {tuple(f.shape)}")
    check_finite(f, name)
    return f


def _check_people(people: object | None) -> torch.Tensor | None:
    if people is None:
        return None
    p = torch.as_tensor(people, dtype=torch.float32)
    if p.ndim != 2 or p.shape[1] != 4:
        raise ValueError(f"people must be (P, 4) (x, y, vx, vy), got shape {tuple(p.shape)}")
    check_finite(p, "people")
    return p


def _field_at(field: torch.Tensor, bev: BEVConfig, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Bilinear values of a BEV field (nx, ny) at metric points x, y (any shape, equal);
    beyond the grid its border values."""
    col = (y - bev.y_min) * (2.0 / (bev.ny * bev.resolution)) - 1.0
    row = (x - bev.x_min) * (2.0 / (bev.nx * bev.resolution)) - 1.0
    g = torch.stack([col.reshape(-1), row.reshape(-1)], dim=-1)[None, :, None, :]
    out = F.grid_sample(field[None, None], g, mode="bilinear", padding_mode="border", align_corners=False)
    return out[0, 0, :, 0].view(x.shape)


def _field_at_robot(field: torch.Tensor, bev: BEVConfig) -> torch.Tensor:
    """The field (nx, ny) at the body frame's origin, where the robot stands (a 0-d tensor)."""
    return _field_at(field, bev, torch.zeros(()), torch.zeros(()))


def _traffic_term(
    roll: Rollout, traffic: torch.Tensor | None, bev: BEVConfig, cfg: MPCConfig
) -> torch.Tensor:
    """(N,) `MPCConfig.w_traffic` times the mean traffic field (nx, ny) at each rollout's
    centre over its last `traffic_tail` seconds; zeros without a field or a weight."""
    n = roll.xy.shape[0]
    if traffic is None or cfg.w_traffic <= 0.0:
        return torch.zeros(n)
    k = max(1, min(roll.xy.shape[1], round(cfg.traffic_tail / cfg.dt)))
    tail = roll.xy[:, -k:]
    return cfg.w_traffic * _field_at(traffic, bev, tail[..., 0], tail[..., 1]).mean(dim=1)


def future_term(roll: Rollout, people: torch.Tensor | None, cfg: MPCConfig) -> torch.Tensor:
    """(N,) charge for waiting in the way of people walking at constant velocity
    (`MPCConfig.w_future`), batched over the rollouts:

        w_future * sum_t e^(-(t - people_horizon) / future_decay) max(0, future_margin - gap_t) dt

    over t in (people_horizon, future_horizon] every `future_dt` seconds, gap_t the footprint-edge
    to person-edge distance between the rollout's footprint at t (its end pose after the
    rollout) and each person (P, 4) (body frame x, y, vx, vy) walking faster than
    `future_speed`. Zeros without people, walkers or a weight."""
    n = roll.xy.shape[0]
    if people is None or cfg.w_future <= 0.0 or people.shape[0] == 0:
        return torch.zeros(n)
    walk = people[torch.linalg.norm(people[:, 2:4], dim=1) > cfg.future_speed]
    if walk.shape[0] == 0:
        return torch.zeros(n)
    steps = math.floor((cfg.future_horizon - cfg.people_horizon) / cfg.future_dt + 1e-9)
    t = cfg.people_horizon + cfg.future_dt * torch.arange(1, steps + 1, dtype=torch.float32)  # (S,)
    idx = (torch.round(t / cfg.dt).long() - 1).clamp(0, roll.xy.shape[1] - 1)
    xy, th = roll.xy[:, idx], roll.theta[:, idx]  # (N, S, 2), (N, S)
    off = torch.tensor(cfg.footprint_offsets, dtype=torch.float32)[:, None, None]
    fx = xy[None, ..., 0] + off * torch.cos(th)[None]  # (F, N, S)
    fy = xy[None, ..., 1] + off * torch.sin(th)[None]
    px = walk[:, 0:1] + walk[:, 2:3] * t[None]  # (P, S)
    py = walk[:, 1:2] + walk[:, 3:4] * t[None]
    dist = torch.hypot(fx[..., None] - px.T[None, None], fy[..., None] - py.T[None, None])
    gap = dist.amin(0) - (cfg.footprint_radius + cfg.person_radius)  # (N, S, P)
    wt = torch.exp(-(t - cfg.people_horizon) / cfg.future_decay)  # (S,)
    per = (cfg.future_margin - gap).clamp_min(0.0).sum(2)  # (N, S)
    return cfg.w_future * (per * wt[None]).sum(1) * cfg.future_dt


def _yield_inputs(
    people: torch.Tensor | None, zone: tuple[float, float, float] | None
) -> tuple[torch.Tensor, tuple[float, float, float]] | None:
    """What `_evaluate`'s yield term needs: the people's (P, 2) velocities and the checked
    zone (radius m, cone degrees, away m/s); None without a zone or without people."""
    if zone is None or people is None or people.shape[0] == 0:
        return None
    z = tuple(float(v) for v in zone)
    if len(z) != 3 or not all(math.isfinite(v) for v in z) or z[0] <= 0 or not 0 < z[1] <= 180:
        raise ValueError(f"yield_zone must be (radius > 0 m, cone in (0, 180] degrees, away m/s), got {zone}")
    return people[:, 2:4], z


def _row(
    cost: torch.Tensor, feas: torch.Tensor, roll: Rollout, terms: dict[str, torch.Tensor], k: int
) -> tuple[torch.Tensor, torch.Tensor, Rollout, dict[str, torch.Tensor]]:
    """Sample k of an `_evaluate` result, as the result of evaluating that sample alone (B = 1;
    every term is computed per sample, so the values are those of a one-sample call)."""
    sl = slice(k, k + 1)
    return (
        cost[sl],
        feas[sl],
        Rollout(roll.xy[sl], roll.theta[sl], roll.v[sl], roll.w[sl]),
        {name: v[sl] for name, v in terms.items()},
    )


class MPPIPlanner:
    """MPPI over unicycle rollouts on a `CostGrid` (B = 1). Stateful only in its warm start
    and its generator; `reset` clears both."""

    def __init__(self, cfg: MPCConfig | None = None) -> None:
        self.cfg = cfg or MPCConfig()
        self._gen = torch.Generator().manual_seed(self.cfg.seed)
        self._mean: torch.Tensor | None = None
        self._primitives = self._make_primitives()
        self._lattice = self._make_lattice(self.cfg.lattice_hold)
        self._search_set = (
            torch.cat([self._primitives, self._make_lattice(max(self.cfg.lattice_hold, 2))])
            if self.cfg.search in ("lattice", "people")
            else None
        )
        self._offsets = torch.tensor(self.cfg.footprint_offsets, dtype=torch.float32)
        self._noise_filter = self._make_noise_filter()
        c = self.cfg
        steps = c.horizon * c.substeps
        self._known_steps = (
            steps if math.isinf(c.known_horizon) else min(steps, math.ceil(c.known_horizon / c.dt - 1e-6))
        )
        """Internal steps from the start that the known-ground rule covers (`known_horizon`)."""
        self._kernel_weights = np.array(
            [
                c.w_goal,
                c.w_goal_path,
                c.v_max * c.horizon * c.delta,
                c.w_map,
                c.w_smooth,
                c.a_max * c.delta,
                c.alpha_max * c.delta,
                c.w_turn,
                c.w_max,
                c.w_people,
                c.w_people_hard,
                c.people_soft,
                c.people_hard,
                c.footprint_radius + c.person_radius,
                c.w_clearance,
            ],
            np.float64,
        )

    def reset(self, seed: int | None = None) -> None:
        """Forget the warm start and reseed (default: the config's seed)."""
        self._gen.manual_seed(self.cfg.seed if seed is None else seed)
        self._mean = None

    def reset_warm_start(self) -> None:
        """Drop the warm start (after a stop or a rotation it describes a stale motion)."""
        self._mean = None

    @property
    def warm_start(self) -> torch.Tensor | None:
        """(H, 2) the previous solution's controls, or None."""
        return None if self._mean is None else self._mean.clone()

    def _make_primitives(self) -> torch.Tensor:
        """(P, H, 2) fixed sequences tried every call: stop, and arcs at two speeds."""
        c, h = self.cfg, self.cfg.horizon
        seqs = [torch.zeros(h, 2)]
        for frac_v in (0.5, 1.0):
            for frac_w in (-0.6, -0.3, 0.0, 0.3, 0.6):
                seqs.append(torch.tensor([frac_v * c.v_max, frac_w * c.w_max]).expand(h, 2))
        return torch.stack(seqs)

    def _make_lattice(self, hold: int) -> torch.Tensor:
        """(L, H, 2) two-segment sequences: each first command held `hold` Delta steps
        (`MPCConfig.lattice_hold`), then kept, straightened, stopped or turned back; (0, H, 2)
        when `hold` is 0."""
        c, h = self.cfg, self.cfg.horizon
        k = min(hold, h)
        if k <= 0:
            return torch.zeros(0, h, 2)
        vs = torch.tensor([min(max(v, c.v_min), c.v_max) for v in c.lattice_speeds], dtype=torch.float32)
        ws = torch.linspace(-c.w_max, c.w_max, c.lattice_turns)
        v1, w1 = (a.reshape(-1) for a in torch.meshgrid(vs, ws, indexing="ij"))
        seqs = []
        for v2, w2 in (
            (v1, w1),
            (v1, torch.zeros_like(w1)),
            (torch.zeros_like(v1), torch.zeros_like(w1)),
            (v1, -w1),
        ):
            u = torch.empty(v1.shape[0], h, 2)
            u[:, :k, 0], u[:, :k, 1] = v1[:, None], w1[:, None]
            u[:, k:, 0], u[:, k:, 1] = v2[:, None], w2[:, None]
            seqs.append(u)
        return torch.unique(torch.cat(seqs), dim=0)

    def _make_noise_filter(self) -> torch.Tensor:
        """(H, H) lower-triangular AR(1) filter: e_k = beta e_{k-1} + sqrt(1 - beta^2) n_k, e_0 = n_0,
        so every step keeps unit variance."""
        h, beta = self.cfg.horizon, self.cfg.noise_beta
        k = torch.arange(h)
        lag = (k[:, None] - k[None, :]).to(torch.float32)
        filt = torch.where(lag >= 0, beta ** lag.clamp_min(0), torch.zeros(()))
        filt[:, 1:] *= math.sqrt(1.0 - beta**2)
        return filt

    def _goal_primitives(self, goal: torch.Tensor) -> torch.Tensor:
        """(2, H, 2): turn toward the goal at the yaw-rate limit, then hold the bearing, at full
        and half speed (a good first guess when there is no warm start)."""
        c = self.cfg
        bearing = math.atan2(float(goal[1]), float(goal[0]))
        heading, ws = 0.0, []
        for _ in range(c.horizon):
            w = max(-c.w_max, min(c.w_max, (bearing - heading) / c.delta))
            ws.append(w)
            heading += w * c.delta
        w = torch.tensor(ws)
        return torch.stack([torch.stack([torch.full_like(w, f * c.v_max), w], -1) for f in (1.0, 0.5)])

    def evaluate(
        self,
        controls: torch.Tensor,
        grid: CostGrid,
        goal: object,
        v0: float,
        w0: float,
        field: torch.Tensor | None = None,
        people: object | None = None,
        yield_zone: tuple[float, float, float] | None = None,
        traffic: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor, Rollout, dict[str, torch.Tensor]]:
        """Cost (N,), feasibility (N,), rollout and per-term costs of commands (N, H, 2)
        (`people`, `yield_zone` and `traffic` as in `solve`).

        Public so tests and diagnostics can score arbitrary sequences on a grid. The terms
        include "intrusion", the people tier's J (`_intrusion`; not part of the cost).
        """
        people = _check_people(people)
        predicted = self._predict_people(people)
        out = self._evaluate(
            clip_controls(controls, self.cfg),
            _lookup_table(
                grid, self.cfg.unknown_cost, self.cfg.clearance if self.cfg.w_clearance > 0 else 0.0
            ),
            grid,
            as_goal(goal),
            v0,
            w0,
            _check_field(field, grid.bev),
            predicted,
            yielding=_yield_inputs(people, yield_zone),
        )
        out[3]["intrusion"] = self._intrusion(out[2], predicted)
        return self._with_extra_terms(out, _check_field(traffic, grid.bev, "traffic"), grid.bev, people)

    def _with_extra_terms(
        self,
        out: tuple[torch.Tensor, torch.Tensor, Rollout, dict[str, torch.Tensor]],
        traffic: torch.Tensor | None,
        bev: BEVConfig,
        people: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor, Rollout, dict[str, torch.Tensor]]:
        """An evaluation with the traffic term (`_traffic_term`) and the future term
        (`future_term`, over `people`) in its terms and its cost."""
        cost, feas, roll, terms = out
        terms["traffic"] = _traffic_term(roll, traffic, bev, self.cfg)
        if traffic is not None and self.cfg.w_traffic > 0:
            cost = cost + terms["traffic"]
        terms["future"] = future_term(roll, people, self.cfg)
        if people is not None and self.cfg.w_future > 0:
            cost = cost + terms["future"]
        return cost, feas, roll, terms

    def _evaluate(
        self,
        u: torch.Tensor,
        tab: torch.Tensor,
        grid: CostGrid,
        goal: torch.Tensor,
        v0: float,
        w0: float,
        field: torch.Tensor | None = None,
        predicted: tuple[torch.Tensor, torch.Tensor, torch.Tensor] | None = None,
        d0_field: torch.Tensor | None = None,
        yielding: tuple[torch.Tensor, tuple[float, float, float]] | None = None,
        depth: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor, Rollout, dict[str, torch.Tensor]]:
        """`predicted`: `_predict_people`; `d0_field`: `field` at the robot (both computed once
        per `solve`; `d0_field` is looked up here when None); `yielding`: the people's (P, 2)
        velocities and `solve`'s `yield_zone`, or None; `depth`: `_penetration`, or None.

        The compiled kernel (`recast_policy.planning.kernel`) computes what
        `_evaluate_reference` does, up to float rounding; the yield term stays in torch."""
        c = self.cfg
        if u.requires_grad or u.dtype != torch.float32:
            return self._evaluate_reference(
                u, tab, grid, goal, v0, w0, field, predicted, d0_field, yielding, depth
            )
        bev = grid.bev
        n, t_all = u.shape[0], c.horizon * c.substeps
        if field is None:
            d0 = float(torch.linalg.norm(goal))
            field_np = _NO_FIELD
        else:
            d0 = float(_field_at_robot(field, bev) if d0_field is None else d0_field)
            field_np = np.ascontiguousarray(field.numpy())
        if predicted is None:
            ppx = ppy = np.zeros((t_all, 0), np.float32)
            pwt = np.zeros(t_all, np.float32)
        else:
            ppx, ppy, pwt = (np.ascontiguousarray(a.numpy()) for a in predicted)
        xy = np.empty((n, t_all, 2), np.float32)
        theta, vel, yaw = (np.empty((n, t_all), np.float32) for _ in range(3))
        cost = np.empty(n, np.float64)
        feasible = np.empty(n, np.bool_)
        terms = np.empty((len(TERM_NAMES), n), np.float64)
        evaluate_rollouts(
            np.ascontiguousarray(u.detach().numpy()),
            float(v0),
            float(w0),
            c.substeps,
            c.dt,
            c.a_max,
            c.alpha_max,
            self._offsets.numpy(),
            c.footprint_offsets.index(0.0),
            np.ascontiguousarray(tab[0].numpy()),
            bev.x_min,
            bev.y_min,
            2.0 / (bev.nx * bev.resolution),
            2.0 / (bev.ny * bev.resolution),
            c.unknown_cost,
            c.unknown_max_range,
            self._known_steps,
            c.semantic_margin_free,
            _NO_FIELD if depth is None else np.ascontiguousarray(depth.numpy()),
            _escape_bound(c.escape_slack),
            field_np,
            float(goal[0]),
            float(goal[1]),
            d0,
            self._kernel_weights,
            ppx,
            ppy,
            pwt,
            xy,
            theta,
            vel,
            yaw,
            cost,
            feasible,
            terms,
        )
        roll = Rollout(*(torch.from_numpy(a) for a in (xy, theta, vel, yaw)))
        out = {name: torch.from_numpy(terms[k]).to(torch.float32) for k, name in enumerate(TERM_NAMES)}
        total = torch.from_numpy(cost).to(torch.float32)
        if yielding is not None and predicted is not None:
            out["yield"] = self._yield_term(roll, predicted, *yielding)
            total = total + out["yield"]
        else:
            out["yield"] = torch.zeros_like(total)
        return total, torch.from_numpy(feasible), roll, out

    def _evaluate_reference(
        self,
        u: torch.Tensor,
        tab: torch.Tensor,
        grid: CostGrid,
        goal: torch.Tensor,
        v0: float,
        w0: float,
        field: torch.Tensor | None = None,
        predicted: tuple[torch.Tensor, torch.Tensor, torch.Tensor] | None = None,
        d0_field: torch.Tensor | None = None,
        yielding: tuple[torch.Tensor, tuple[float, float, float]] | None = None,
        depth: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor, Rollout, dict[str, torch.Tensor]]:
        """`_evaluate` in torch operations: the readable specification of the cost (the module
        docstring), the tests' reference for the compiled kernel, and the path taken for
        commands that need gradients."""
        c = self.cfg
        roll = unicycle_rollout(u, v0, w0, c)
        # Footprint disc centres (F, N, T) along every rollout, looked up in one kernel.
        off = self._offsets[:, None, None]
        px, py = roll.xy[..., 0], roll.xy[..., 1]
        fx = px[None] + off * torch.cos(roll.theta)[None]
        fy = py[None] + off * torch.sin(roll.theta)[None]
        cost_fp, flag, prox, *margin = _sample(tab, grid.bev, fx, fy)
        centre = c.footprint_offsets.index(0.0)
        cost_c, flag_c = cost_fp[centre], flag[centre]
        off_grid = flag_c < 0.5
        cost_c = torch.where(off_grid, c.unknown_cost, cost_c)
        unknown_c = off_grid | ((flag_c > 1.5) & (flag_c < 2.5))
        reach = torch.hypot(px, py)
        far = reach > c.unknown_max_range
        hit = flag > 2.5
        if depth is not None:  # the escape rule (`MPCConfig.escape_slack`)
            zero = torch.zeros_like(self._offsets)
            pen0 = _sample(depth[None, None], grid.bev, self._offsets, zero)[0].double()
            start = (_sample(tab, grid.bev, self._offsets, zero)[1] > 2.5) & torch.isfinite(pen0)
            pen = _sample(depth[None, None], grid.bev, fx, fy)[0].double()
            run = torch.cumprod(hit.to(torch.int32), dim=-1).bool() & start[:, None, None]
            hit = hit & ~(run & (pen <= pen0[:, None, None] + _escape_bound(c.escape_slack)))
        feasible = ~(hit.any(0).any(1) | (unknown_c & far)[:, : self._known_steps].any(1))
        if margin:  # the centre in a margin cell (`MPCConfig.semantic_margin`); free near a start in it
            zero = torch.zeros(1)
            free = c.semantic_margin_free if float(_sample(tab, grid.bev, zero, zero)[3][0]) > 0.5 else -1.0
            feasible &= ~((margin[0][centre] > 0.5) & (reach > free)).any(1)

        wp = roll.waypoints(c.substeps)
        if field is None:
            d0 = torch.linalg.norm(goal)
            d = torch.hypot(wp[..., 0] - goal[0], wp[..., 1] - goal[1])  # (N, H)
        else:  # the route's cost-to-go (`recast_policy.planning.route`) instead of the crow's flight
            d0 = _field_at_robot(field, grid.bev) if d0_field is None else d0_field
            d = _field_at(field, grid.bev, wp[..., 0], wp[..., 1])
        scale = c.v_max * c.horizon * c.delta
        goal_term = c.w_goal * ((d[:, -1] - d0) + c.w_goal_path * (d - d0).mean(1)) / scale
        map_term = c.w_map * cost_c.mean(1)
        prev = torch.cat(
            [torch.tensor([[v0, w0]], dtype=torch.float32).expand(u.shape[0], 1, 2), u[:, :-1]], 1
        )
        du = u - prev
        smooth = c.w_smooth * (
            (du[..., 0] / (c.a_max * c.delta)) ** 2 + (du[..., 1] / (c.alpha_max * c.delta)) ** 2
        ).mean(1)
        turn = c.w_turn * (roll.w / c.w_max).pow(2).mean(1)
        people_term = self._people_term(fx, fy, predicted)
        clear_term = c.w_clearance * prox.mean(dim=(0, 2))
        total = goal_term + map_term + smooth + turn + people_term + clear_term
        if yielding is not None and predicted is not None:
            yield_term = self._yield_term(roll, predicted, *yielding)
            total = total + yield_term
        else:
            yield_term = torch.zeros_like(total)
        terms = {
            "goal": goal_term,
            "map": map_term,
            "smooth": smooth,
            "turn": turn,
            "people": people_term,
            "clearance": clear_term,
            "yield": yield_term,
            "progress": d0 - d[:, -1],
        }
        return total, feasible, roll, terms

    def _predict_people(
        self, people: torch.Tensor | None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor] | None:
        """Constant-velocity predictions of people (P, 4) at the rollouts' T substeps: x (T, P'),
        y (T, P') and the time weight (T,); None without people. Once per `solve`. P' = P, or
        the P people first and then the copies beside those walking at the robot
        (`MPCConfig.people_pass_side`, `oncoming_people`) and the turned predictions of each
        walker (`MPCConfig.people_fan_deg`, `fan_people`)."""
        if people is None or people.shape[0] == 0:
            return None
        c = self.cfg
        if c.people_pass_side > 0:
            people = oncoming_people(people, c.people_pass_side, c.people_fan_speed)
        if c.people_fan_deg > 0:
            people = fan_people(people, c.people_fan_deg, c.people_fan_speed)
        t = (torch.arange(c.horizon * c.substeps, dtype=torch.float32) + 1.0) * c.dt  # (T,)
        px = people[:, 0:1] + people[:, 2:3] * t[None]  # (P, T)
        py = people[:, 1:2] + people[:, 3:4] * t[None]
        wt = torch.exp(-t / c.people_decay) * (t <= c.people_horizon)  # (T,)
        # contiguous once here, so every evaluation's numpy view of them is free (no copy)
        return px.T.contiguous(), py.T.contiguous(), wt

    def _yield_term(
        self,
        roll: Rollout,
        predicted: tuple[torch.Tensor, torch.Tensor, torch.Tensor],
        vel: torch.Tensor,
        zone: tuple[float, float, float],
    ) -> torch.Tensor:
        """(N,) cost of moving toward people the robot yields to (`MPCConfig.w_yield`): the
        yield instruction's own test (within `radius` m and `cone_deg` of the heading, not
        walking away faster than `away` m/s) on each rollout's pose and each person's
        prediction, over the first `yield_horizon` seconds."""
        c = self.cfg
        radius, cone_deg, away = zone
        n_t = max(1, min(roll.xy.shape[1], round(c.yield_horizon / c.dt)))
        px, py, _ = predicted
        px, py = px[:, : vel.shape[0]], py[:, : vel.shape[0]]  # the people, not their fans
        rx = px[None, :n_t] - roll.xy[:, :n_t, 0, None]  # (N, n_t, P)
        ry = py[None, :n_t] - roll.xy[:, :n_t, 1, None]
        dist = torch.hypot(rx, ry).clamp_min(1e-6)
        th = roll.theta[:, :n_t, None]
        cos_b = (rx * torch.cos(th) + ry * torch.sin(th)) / dist
        leaving = (rx * vel[:, 0] + ry * vel[:, 1]) / dist > away
        held = (dist < radius) & (cos_b > math.cos(math.radians(cone_deg))) & ~leaving
        toward = roll.v[:, :n_t, None] * cos_b
        excess = torch.where(held, (toward - c.yield_speed).clamp_min(0.0), 0.0)
        return c.w_yield * excess.sum(dim=(1, 2)) * c.dt

    def _people_term(
        self,
        fx: torch.Tensor,
        fy: torch.Tensor,
        predicted: tuple[torch.Tensor, torch.Tensor, torch.Tensor] | None,
    ) -> torch.Tensor:
        """(N,) cost of coming near predicted people (`_predict_people`); footprint discs
        fx, fy (F, N, T)."""
        c = self.cfg
        if predicted is None:
            return torch.zeros(fx.shape[1])
        px, py, wt = predicted
        dist = torch.hypot(fx[..., None] - px[None, None], fy[..., None] - py[None, None])
        gap = dist.amin(0) - (c.footprint_radius + c.person_radius)  # (N, T, P)
        soft = (c.people_soft - gap).clamp_min(0.0)
        hard = (c.people_hard - gap).clamp_min(0.0)
        per = (c.w_people * soft + c.w_people_hard * hard).sum(2)  # (N, T)
        return (per * wt[None]).sum(1) * c.dt

    def _intrusion(
        self, roll: Rollout, predicted: tuple[torch.Tensor, torch.Tensor, torch.Tensor] | None
    ) -> torch.Tensor:
        """(N,) time-weighted intrusion of each rollout's footprint into `people_veto_margin`
        of the predicted people, J = sum_t e^(-t / people_decay) max(0, margin - gap_t) dt
        (weights of `_predict_people`, so zero beyond `people_horizon`); zeros without people
        or with the tier off."""
        c = self.cfg
        n = roll.xy.shape[0]
        if predicted is None or c.people_veto_margin <= 0:
            return torch.zeros(n)
        px, py, wt = predicted
        keep = wt > 0
        th = roll.theta[:, keep]
        off = self._offsets[:, None, None]
        fx = roll.xy[None, :, keep, 0] + off * torch.cos(th)[None]  # (F, N, T')
        fy = roll.xy[None, :, keep, 1] + off * torch.sin(th)[None]
        dist = torch.hypot(fx[..., None] - px[keep][None, None], fy[..., None] - py[keep][None, None])
        gap = dist.amin(0) - (c.footprint_radius + c.person_radius)  # (N, T', P)
        per = (c.people_veto_margin - gap).clamp_min(0.0).sum(2)  # (N, T')
        return (per * wt[keep][None]).sum(1) * c.dt

    def _rank(self, cost: torch.Tensor, feas: torch.Tensor, intr: torch.Tensor) -> tuple[torch.Tensor, int]:
        """Selection cost of one evaluation and its tier: infeasible samples inf; with the
        people tier on (`MPCConfig.people_veto_margin`), tier 0 when some feasible sample keeps
        the margin (the others inf), else tier 1 with `w_people_veto` J added."""
        c = self.cfg
        cost_f = torch.where(feas, cost, torch.full_like(cost, math.inf))
        if c.people_veto_margin <= 0:
            return cost_f, 0
        clear = feas & (intr <= 0)
        if bool(clear.any()):
            return torch.where(clear, cost_f, torch.full_like(cost_f, math.inf)), 0
        return cost_f + c.w_people_veto * intr, 1

    def _heading_term(
        self, roll: Rollout, field: torch.Tensor | None, goal: torch.Tensor, bev: BEVConfig
    ) -> torch.Tensor:
        """(N,) mean over the Delta steps of the radians between each rollout's heading and
        the way downhill on `field` where it is (central differences one cell apart), or
        toward `goal` without one. The mean, not the final heading: a sequence that turns away
        first and back later (the lattice's turn-back follow-up) would otherwise score as
        facing the route while the robot only ever executes its first Delta."""
        k = self.cfg.substeps
        xy, th = roll.xy[:, k - 1 :: k], roll.theta[:, k - 1 :: k]  # (N, H, 2), (N, H)
        x, y = xy[..., 0], xy[..., 1]
        if field is None:
            want = torch.atan2(goal[1] - y, goal[0] - x)
        else:
            h = bev.resolution
            gx = _field_at(field, bev, x + h, y) - _field_at(field, bev, x - h, y)
            gy = _field_at(field, bev, x, y + h) - _field_at(field, bev, x, y - h)
            want = torch.atan2(-gy, -gx)
        return torch.remainder(th - want + math.pi, 2.0 * math.pi).sub(math.pi).abs().mean(-1)

    def search(
        self,
        grid: CostGrid,
        goal: object,
        v0: float = 0.0,
        w0: float = 0.0,
        field: torch.Tensor | None = None,
        people: object | None = None,
        yield_zone: tuple[float, float, float] | None = None,
        traffic: torch.Tensor | None = None,
    ) -> MPCSolution:
        """The lattice search (`MPCConfig.search` "lattice"): every sequence of the lattice, the
        fixed primitives, the goal primitives and the warm start scored once; the cheapest
        feasible one wins, within the people tier (`people_veto_margin`), with
        `w_heading` times `_heading_term` on top of `solve`'s cost. Arguments as in `solve`.
        """
        c = self.cfg
        if self._search_set is None:
            raise RuntimeError('MPPIPlanner.search needs MPCConfig(search="lattice" or "people")')
        g = as_goal(goal)
        if not (math.isfinite(v0) and math.isfinite(w0)):
            raise ValueError(f"v0 and w0 must be finite, got {v0}, {w0}")
        field = _check_field(field, grid.bev)
        seqs = [self._search_set, self._goal_primitives(g)]
        if self._mean is not None:  # the previous plan, shifted by one Delta
            seqs.append(torch.cat([self._mean[1:], self._mean[-1:]], 0)[None])
        u = clip_controls(torch.cat(seqs, 0), c)
        cost, feas, roll, terms = self.evaluate(
            u,
            grid,
            g,
            v0,
            w0,
            field=field,
            people=people,
            yield_zone=yield_zone,
            traffic=traffic if c.w_traffic > 0 else None,
        )
        terms["heading"] = self._heading_term(roll, field, g, grid.bev)
        cost = cost + c.w_heading * terms["heading"]
        n_feasible = int(feas.sum())
        cost_f, _ = self._rank(cost, feas, terms["intrusion"])
        if n_feasible == 0:
            k, feasible = 0, False  # the stop sequence: the caller stops
        else:
            k, feasible = int(torch.argmin(cost_f)), True
        self._mean = u[k].clone() if feasible else None
        ranked = torch.isfinite(cost_f)
        n_top = min(c.num_candidates, max(int(ranked.sum()), 1))
        top = torch.topk(-torch.where(ranked, cost_f, torch.full_like(cost_f, 1e30)), n_top).indices
        return MPCSolution(
            controls=u[k].clone(),
            waypoints=roll.waypoints(c.substeps)[k],
            path=roll.xy[k],
            cost=float(cost[k]) if feasible else math.inf,
            feasible=feasible,
            n_feasible=n_feasible,
            n_samples=u.shape[0],
            progress=float(terms["progress"][k]),
            terms={name: float(v[k]) for name, v in terms.items()},
            candidates=roll.waypoints(c.substeps)[top] if feasible else torch.zeros(0, c.horizon, 2),
            heading=roll.theta[k],
            velocity=torch.stack([roll.v[k], roll.w[k]], -1),
        )

    def solve(
        self,
        grid: CostGrid,
        goal: object,
        v0: float = 0.0,
        w0: float = 0.0,
        field: torch.Tensor | None = None,
        people: object | None = None,
        yield_zone: tuple[float, float, float] | None = None,
        traffic: torch.Tensor | None = None,
    ) -> MPCSolution:
        """Optimise the command sequence for one planning step.

        Args:
            grid: the cost grid in the current body frame (B = 1).
            goal: body-frame goal (x, y), metres; may lie beyond the grid. With `field`, the
                point the goal primitives aim at (the route's view point).
            v0: current speed, m/s. w0: current yaw rate, rad/s.
            field: optional (nx, ny) cost-to-go to the goal on the BEV grid (metres of route,
                `RouteGuide.body_field`); goal progress is then measured on it.
            people: optional (P, 4) tracked people, body frame (x, y, vx, vy) in m and m/s
                (`recast_policy.runtime.people`); rollouts are costed against their
                constant-velocity predictions.
            yield_zone: optional (radius m, cone degrees, away m/s) of a yield instruction:
                rollouts are charged for moving toward the predicted people in it
                (`MPCConfig.w_yield`).
            traffic: optional (nx, ny) people traffic in [0, 1) on the BEV grid
                (`recast_policy.runtime.people.TrafficMemory`); rollouts are charged for
                ending on it (`MPCConfig.w_traffic`).
        """
        c = self.cfg
        g = as_goal(goal)
        field = _check_field(field, grid.bev)
        traffic = _check_field(traffic, grid.bev, "traffic") if c.w_traffic > 0 else None
        people = _check_people(people)
        if not (math.isfinite(v0) and math.isfinite(w0)):
            raise ValueError(f"v0 and w0 must be finite, got {v0}, {w0}")
        tab = _lookup_table(grid, c.unknown_cost, c.clearance if c.w_clearance > 0 else 0.0)
        predicted = self._predict_people(people)
        d0 = None if field is None else _field_at_robot(field, grid.bev)
        yielding = _yield_inputs(people, yield_zone)
        depth = _penetration(tab, grid, self._offsets, c.escape_slack)

        def evaluate(u: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, Rollout, dict[str, torch.Tensor]]:
            out = self._evaluate(u, tab, grid, g, v0, w0, field, predicted, d0, yielding, depth)
            out[3]["intrusion"] = self._intrusion(out[2], predicted)
            return self._with_extra_terms(out, traffic, grid.bev, people)

        h = c.horizon
        if self._mean is None:
            mean = torch.zeros(h, 2)
            mean[:, 0] = min(max(v0, c.v_min), c.v_max)
        else:  # warm start: the previous solution shifted by one Delta
            mean = torch.cat([self._mean[1:], self._mean[-1:]], 0)
        fixed = torch.cat([self._primitives, self._goal_primitives(g)], 0)
        n_rand = c.num_samples - fixed.shape[0] - 1
        sig = torch.tensor([c.sigma_v, c.sigma_w])
        best_u = None
        best_rank = (2, math.inf)  # (people tier, selection cost): lower is better
        best_eval: tuple[torch.Tensor, torch.Tensor, Rollout, dict[str, torch.Tensor]] | None = None
        n_feasible = 0
        candidates = torch.zeros(0, h, 2)
        for it in range(c.iterations):
            white = torch.randn(n_rand, h, 2, generator=self._gen)
            noise = torch.einsum("hk,nkc->nhc", self._noise_filter, white) * sig * (c.sigma_decay**it)
            extra = self._lattice if it == 0 else self._lattice[:0]
            u = clip_controls(torch.cat([mean[None], fixed, extra, mean[None] + noise], 0), c)
            cost, feas, roll_it, terms_it = evaluate(u)
            n_feasible = int(feas.sum())
            if n_feasible == 0:
                continue
            cost_f, tier = self._rank(cost, feas, terms_it["intrusion"])
            ranked = torch.isfinite(cost_f)
            top = torch.topk(-cost_f, min(c.num_candidates, int(ranked.sum()))).indices
            candidates = roll_it.waypoints(c.substeps)[top]
            k = int(torch.argmin(cost_f))
            if (tier, float(cost_f[k])) < best_rank:
                best_rank, best_u = (tier, float(cost_f[k])), u[k].clone()
                best_eval = _row(cost, feas, roll_it, terms_it, k)
            wts = torch.softmax(-(cost_f - cost_f[k]) / c.temperature, dim=0)
            mean = (wts[:, None, None] * torch.where(ranked[:, None, None], u, 0.0)).sum(0)
        mean_u = clip_controls(mean, c)
        final = evaluate(mean_u[None])
        f_intr = float(final[3]["intrusion"][0])
        f_tier = 0 if c.people_veto_margin <= 0 or f_intr <= 0 else 1
        f_rank = (f_tier, float(final[0][0]) + (c.w_people_veto * f_intr if f_tier else 0.0))
        if bool(final[1][0]) and f_rank <= best_rank:
            best_u = mean_u  # `final` is already its evaluation
            feasible = True
        else:
            feasible = best_u is not None
            if best_eval is not None:  # the best sample's own row of its iteration's evaluation
                final = best_eval
            else:
                best_u = torch.zeros(h, 2)  # brake: nothing is feasible, the caller stops
                final = evaluate(best_u[None])
        cost, feas, roll, terms = final
        self._mean = best_u.clone() if feasible else None
        sol = MPCSolution(
            controls=best_u,
            waypoints=roll.waypoints(c.substeps)[0],
            path=roll.xy[0],
            cost=float(cost[0]) if feasible else math.inf,
            feasible=feasible and bool(feas[0]),
            n_feasible=n_feasible,
            n_samples=c.num_samples,
            progress=float(terms["progress"][0]),
            terms={k: float(v[0]) for k, v in terms.items()},
            candidates=candidates,
            heading=roll.theta[0],
            velocity=torch.stack([roll.v[0], roll.w[0]], -1),
        )
        logger.debug(
            "mpc: cost %.3f feasible %s (%d/%d) progress %.2f m",
            sol.cost,
            sol.feasible,
            n_feasible,
            c.num_samples,
            sol.progress,
        )
        return sol
