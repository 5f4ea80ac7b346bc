"""Figure: what each kind of knowledge is worth to the collision rate, on one offset.

    python scripts/fig_cr_ladder.py [--out docs/results/cr_ladder.png]

Draws the CR (episodes with any collision, with its 95 % Wilson interval) of stored records of
`dynanav85` offset 0 made on one machine kind (`docs/results/dynanav85_avx512/`, the AMD EPYC
with AVX-512), in five groups:

* RECAST-MPC at its defaults (since session 56);
* RECAST-MPC at the defaults of the sessions before 56 (before the carried preference's double
  count and the objects' half-widths were fixed; each record's row in `docs/results/README.md`
  gives its commit), its person tracker replaced by the simulator's truth about the
  people a forward camera could show (`scripts/diag_true_people.py --method=
  mpc_true_people_camera`), then about everyone within 10 m (`mpc_true_people`), each also
  predicted by what people did next where they walked before in the episode
  (`mpc_true_people_camera_history`, `mpc_true_people_history`) or, walking along the robot's
  true route, following it (`mpc_true_people_route_follow`), and with its people measured at
  their torso's surface (`NavigatorConfig.person_point`);
* RECAST-MPC in session 44's lattice regime (the lattice search, no slow-down near people, a
  judge answering after 1 Delta without noise), handed more and more foresight of the crowd:
  the people's true present state at constant velocity, the crowd model with straight walks
  for the routes, the crowd model without the turn back at a route's end, the crowd model
  itself, and the true static map as well;
* the privileged expert's local planner driven by RECAST-MPC's own perception (route memory,
  judge, tracker: `scripts/diag_expert_planner.py`), with each person pushed 0.2 m on to
  their centre from the ground point or from the torso's surface, acting only on the MPC's GO
  or keeping RECAST-MPC's instruction rules, then with the camera's true people, then with the
  true walls in the route memory as well;
* the privileged expert's own planner with a camera's knowledge of people and of the static
  scene (`expert_cv_camera_map`: every body known whole once any part of it was seen, the
  instruction's terrain and objects true), the same with people seen only in a line of sight
  (`expert_cv_camera_map_occluded`), and with the crowd model's foresight (no turn back).

and marks the navigator issue's target (CR <= 25 %) and `dwa`'s CR on the same episodes. Each
rung names the record it reads; the table goes to the same path with `.md`. A rung whose
record is missing is refused by name.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from envs.protocol import load_records
from envs.stats import wilson_interval

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs/results"


@dataclass(frozen=True)
class Rung:
    label: str
    group: str
    record: str
    """Path of an `episodes.jsonl` under docs/results."""


AVX = "dynanav85_avx512"
RUNGS: tuple[Rung, ...] = (
    Rung("the person tracker (the defaults)", "RECAST-MPC, defaults", f"{AVX}/mpc.episodes.jsonl"),
    Rung(
        "the person tracker (the record standing in session 55)",
        "RECAST-MPC, defaults before session 56",
        f"{AVX}/mpc_session55.episodes.jsonl",
    ),
    Rung(
        "true people within the camera's view, kept 2 s",
        "RECAST-MPC, defaults before session 56",
        f"{AVX}/mpc_true_people_camera.episodes.jsonl",
    ),
    Rung(
        "true camera people, predicted by where the camera saw people walk",
        "RECAST-MPC, defaults before session 56",
        f"{AVX}/mpc_true_people_camera_history.episodes.jsonl",
    ),
    Rung(
        "true people all round (10 m)",
        "RECAST-MPC, defaults before session 56",
        f"{AVX}/mpc_true_people.episodes.jsonl",
    ),
    Rung(
        "true people all round, predicted by where people walked before",
        "RECAST-MPC, defaults before session 56",
        f"{AVX}/mpc_true_people_history.episodes.jsonl",
    ),
    Rung(
        "true people all round, walkers along the true route follow it",
        "RECAST-MPC, defaults before session 56",
        f"{AVX}/mpc_true_people_route_follow.episodes.jsonl",
    ),
    Rung(
        "the tracker, people at their torso surface +0.2 m",
        "RECAST-MPC, defaults before session 56",
        f"{AVX}/mpc_person_surface02.episodes.jsonl",
    ),
    Rung("the person tracker", "RECAST-MPC, lattice regime", f"{AVX}/mpc_lattice_fast_judge.episodes.jsonl"),
    Rung(
        "true people, constant velocity",
        "RECAST-MPC, lattice regime",
        f"{AVX}/mpc_true_people_lattice.episodes.jsonl",
    ),
    Rung(
        "crowd model, routes as straight walks",
        "RECAST-MPC, lattice regime",
        f"{AVX}/mpc_model_people_lattice_route_blind.episodes.jsonl",
    ),
    Rung(
        "crowd model, no turn back",
        "RECAST-MPC, lattice regime",
        f"{AVX}/mpc_model_people_lattice_no_turnback.episodes.jsonl",
    ),
    Rung("crowd model", "RECAST-MPC, lattice regime", f"{AVX}/mpc_model_people_lattice.episodes.jsonl"),
    Rung(
        "crowd model and the true static map",
        "RECAST-MPC, lattice regime",
        f"{AVX}/mpc_true_map_model_people_lattice.episodes.jsonl",
    ),
    Rung(
        "the person tracker",
        "expert's planner on RECAST-MPC's perception",
        f"{AVX}/mpc_expert_planner.episodes.jsonl",
    ),
    Rung(
        "the tracker, ground points +0.2 m",
        "expert's planner on RECAST-MPC's perception",
        f"{AVX}/mpc_expert_planner_depth02.episodes.jsonl",
    ),
    Rung(
        "the tracker, torso surface +0.2 m",
        "expert's planner on RECAST-MPC's perception",
        f"{AVX}/mpc_expert_planner_surface02.episodes.jsonl",
    ),
    Rung(
        "ground points +0.2 m, only on the MPC's GO",
        "expert's planner on RECAST-MPC's perception",
        f"{AVX}/mpc_expert_planner_go_depth02.episodes.jsonl",
    ),
    Rung(
        "ground points +0.2 m, RECAST-MPC's instruction rules kept",
        "expert's planner on RECAST-MPC's perception",
        f"{AVX}/mpc_expert_planner_rules_depth02.episodes.jsonl",
    ),
    Rung(
        "true people within the camera's view, kept 2 s",
        "expert's planner on RECAST-MPC's perception",
        f"{AVX}/mpc_expert_planner_camera_people.episodes.jsonl",
    ),
    Rung(
        "and the true walls in the route memory",
        "expert's planner on RECAST-MPC's perception",
        f"{AVX}/mpc_expert_planner_true_map_camera_people.episodes.jsonl",
    ),
    Rung(
        "camera's people (constant velocity), camera's map",
        "privileged expert's planner",
        f"{AVX}/expert_cv_camera_map.episodes.jsonl",
    ),
    Rung(
        "the same, no one seen through a wall or a tall body",
        "privileged expert's planner",
        f"{AVX}/expert_cv_camera_map_occluded.episodes.jsonl",
    ),
    Rung(
        "crowd model without the turn back, true map",
        "privileged expert's planner",
        f"{AVX}/expert_model_no_turnback.episodes.jsonl",
    ),
)
DWA = "dynanav85/dwa.episodes.jsonl"
"""`dwa` on offset 0 (made on another machine; session 40 repeated every outcome on this one)."""
TARGET = 25.0


def rung_row(rung: Rung, root: Path = RESULTS) -> dict:
    """CR and its interval for one rung; FileNotFoundError naming the rung if its record is
    missing, ValueError if it holds no episode."""
    path = root / rung.record
    if not path.exists():
        raise FileNotFoundError(f"rung {rung.label!r}: no record at {path}")
    recs = list(load_records(path).values())
    if not recs:
        raise ValueError(f"rung {rung.label!r}: {path} holds no episode")
    k, n = sum(bool(r.get("collision")) for r in recs), len(recs)
    lo, hi = wilson_interval(k, n)
    return {
        "label": rung.label,
        "group": rung.group,
        "record": rung.record,
        "episodes": n,
        "CR": 100.0 * k / n,
        "lo": 100.0 * lo,
        "hi": 100.0 * hi,
        "SR": 100.0 * sum(bool(r.get("success")) for r in recs) / n,
    }


def cr_of(record: str, root: Path = RESULTS) -> float:
    recs = list(load_records(root / record).values())
    return 100.0 * sum(bool(r.get("collision")) for r in recs) / len(recs)


def table(rows: Sequence[dict], dwa: float | None) -> str:
    lines = [
        "dynanav85 offset 0, AMD EPYC with AVX-512 records; CR with its 95 % Wilson interval.",
        "",
        "| group | rung | episodes | SR | CR | 95 % interval | record |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['group']} | {r['label']} | {r['episodes']} | {r['SR']:.1f} | {r['CR']:.1f} | "
            f"{r['lo']:.1f}-{r['hi']:.1f} | `{r['record']}` |"
        )
    lines.append("")
    lines.append(
        f"Target: CR <= {TARGET:g} %." + ("" if dwa is None else f" `dwa`: CR {dwa:.1f} % (`{DWA}`).")
    )
    return "\n".join(lines) + "\n"


def draw(rows: Sequence[dict], path: Path, dwa: float | None) -> Path:
    """Horizontal bars, one per rung, grouped, top to bottom in `rows`' order."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {}
    palette = ("#c0392b", "#e67e22", "#27ae60", "#2471a3", "#7f8c8d")
    for r in rows:
        colours.setdefault(r["group"], palette[len(colours) % len(palette)])
    fig, ax = plt.subplots(figsize=(9, 0.42 * len(rows) + 1.6))
    ys = list(range(len(rows)))[::-1]
    for y, r in zip(ys, rows, strict=True):
        ax.barh(y, r["CR"], color=colours[r["group"]], alpha=0.85)
        ax.errorbar(r["CR"], y, xerr=[[r["CR"] - r["lo"]], [r["hi"] - r["CR"]]], color="k", lw=0.8, capsize=2)
        ax.text(r["hi"] + 1.0, y, f"{r['CR']:.1f}", va="center", fontsize=7)
    ax.set_yticks(ys, [r["label"] for r in rows], fontsize=8)
    ax.axvline(TARGET, color="k", ls=":", lw=1.0)
    ax.text(TARGET + 0.5, len(rows) - 0.4, f"target {TARGET:g} %", fontsize=7)
    if dwa is not None:
        ax.axvline(dwa, color="#d35400", ls="--", lw=1.0)
        ax.text(dwa + 0.5, len(rows) - 0.4, f"dwa {dwa:.1f} %", fontsize=7, color="#d35400")
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in colours.values()]
    ax.legend(handles, list(colours), fontsize=7, loc="lower right")
    ax.set_xlim(0, 100)
    ax.set_xlabel("CR, % of episodes with a collision (dynanav85 offset 0)")
    ax.set_title("What each kind of knowledge is worth to the collision rate")
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv: Sequence[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(RESULTS / "cr_ladder.png"), help="the figure's path")
    args = ap.parse_args(argv)
    try:
        rows = [rung_row(r) for r in RUNGS]
    except (FileNotFoundError, ValueError) as err:
        raise SystemExit(str(err)) from err
    dwa = cr_of(DWA) if (RESULTS / DWA).exists() else None
    out = Path(args.out)
    draw(rows, out, dwa)
    out.with_suffix(".md").write_text(table(rows, dwa))
    print(table(rows, dwa))
    print(f"wrote {out} and {out.with_suffix('.md')}")
    return rows


if __name__ == "__main__":
    sys.exit(0 if main() else 1)
