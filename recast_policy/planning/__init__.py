"""The training-free navigator's planner (Section III-C, last paragraph): the MPC's BEV cost
grid (pivot map carried by odometry, overwritten by the current map, depth obstacles), a
sampling MPC (MPPI) over unicycle rollouts, the safety rules around it (current-map veto,
rotate in place, documented failures), a waypoint-tracking controller and a watchdog.

One control loop, as the runtime wires it (every Delta: watchdog, grid, plan; every 0.1 s:
the controller on the latest plan)::

    acm, cfg = ACMapConfig.preset("sim"), MPCConfig()
    planner, ctrl, dog = TrainingFreePlanner(cfg, acm), WaypointController(cfg), Watchdog.from_config(cfg)
    obst_pv = depth_obstacles(pivot_depth, acm, cfg)                    # once per pivot
    # every Delta:
    check = dog.check(now, frame_time, odom_time)
    if not check.ok:
        plan = Plan.stopped(check.status, cfg.horizon, check.message)
    else:
        grid = build_cost_grid(cur.score, cur.coverage, acm, cfg,
                               score_pv=pv.score, coverage_pv=pv.coverage, pose_pv_cur=pose_pv_cur,
                               obstacles_cur=depth_obstacles(depth, acm, cfg),
                               obstacles_pv=obst_pv)
        plan = planner.plan(grid, goal_body, v, w)                       # plan_pose = pose now
    # every env step:
    v_cmd, w_cmd = ctrl.command(plan, pose_plan_cur, elapsed, v, w)
"""

from recast_policy.planning.config import MPCConfig
from recast_policy.planning.controller import WaypointController
from recast_policy.planning.grid import (
    CostGrid,
    GridSource,
    build_cost_grid,
    carry_pivot,
    depth_ground,
    depth_obstacles,
    dilate,
    escapable_near,
    lift_depth_strided,
    merge_maps,
    person_cells,
    person_points,
    select_memory,
    transport_grid,
    with_ground_memory,
    with_margin,
    with_memory,
    with_zones,
    zone_depth,
)
from recast_policy.planning.ground_memory import GroundMemory
from recast_policy.planning.mpc import MPCSolution, MPPIPlanner
from recast_policy.planning.planner import (
    Plan,
    PlanStatus,
    RouteTarget,
    TrainingFreePlanner,
    goal_in_view,
    rotation_direction,
    zone_turn_depths,
)
from recast_policy.planning.rollout import Rollout, clip_controls, footprint_points, unicycle_rollout
from recast_policy.planning.route import RouteConfig, RouteGuide, RouteMemory
from recast_policy.planning.watchdog import Watchdog, WatchdogResult

__all__ = [
    "CostGrid",
    "GridSource",
    "GroundMemory",
    "MPCConfig",
    "MPCSolution",
    "MPPIPlanner",
    "Plan",
    "PlanStatus",
    "Rollout",
    "RouteConfig",
    "RouteGuide",
    "RouteMemory",
    "RouteTarget",
    "TrainingFreePlanner",
    "Watchdog",
    "WatchdogResult",
    "WaypointController",
    "build_cost_grid",
    "carry_pivot",
    "clip_controls",
    "depth_ground",
    "depth_obstacles",
    "dilate",
    "escapable_near",
    "footprint_points",
    "goal_in_view",
    "lift_depth_strided",
    "merge_maps",
    "person_cells",
    "person_points",
    "rotation_direction",
    "select_memory",
    "transport_grid",
    "unicycle_rollout",
    "with_ground_memory",
    "with_margin",
    "with_memory",
    "with_zones",
    "zone_depth",
    "zone_turn_depths",
]
