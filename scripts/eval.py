"""Evaluate a navigation method on a benchmark suite (DESIGN.md "Contracts").

    python scripts/eval.py --method=expert --suite=dynanav85 [--limit=N] [--seed-offset=S]
                           [--instruction=KIND] [--workers=W] [--video] [--no-people] --out=DIR
                           mpc only: [--judge-noise=X] [--lag=MIN-MAX] [--no-route]
                                     [--set FIELD=VALUE ...]

`--set` overrides a `NavigatorConfig` field (`--set person_slow_factor=1.0`) or, with a
section prefix, a field of one of its parts: `mpc.` (MPCConfig, `--set mpc.w_people=0.5`),
`route.` (RouteConfig), `people.` (TrackerConfig), `guard.` (GuardConfig), `acmap.` (ACMapConfig),
`traffic.` (TrafficConfig); it may repeat.
The overrides are recorded in summary.json. `--instruction` keeps only the episodes of one
instruction kind (`none`: those without one), after `--limit`; summary.json records it, and
its figures are that subset's, not the suite's.

Writes DIR/episodes.jsonl (one record per episode, appended as episodes finish, so an
interrupted run keeps them and a rerun with the same arguments skips them), DIR/run.json (the
arguments that decide the episodes: a rerun into DIR with other ones is refused), DIR/summary.json
and DIR/summary.md (a table per scene). Methods: goal, dwa, dwa_fox, expert, expert_no_instruction,
expert_cv, mpc.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import multiprocessing as mp
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from envs.methods import METHODS
from envs.protocol import (
    FROZEN,
    SUITES,
    EpisodeSpec,
    check_frozen,
    run_episode,
    suite_episodes,
    suite_hash,
    summarize,
    summary_markdown,
)
from recast_policy.runtime.method import RecastMPCMethod
from recast_policy.runtime.navigator import NavigatorConfig
from recast_policy.utils.machine import machine_info

# RECAST's methods join the benchmark's registry here: the environments know nothing of the
# policy package.
METHODS.setdefault("mpc", RecastMPCMethod)
RECAST_METHODS = ("mpc",)

log = logging.getLogger("eval")


@dataclass
class Args:
    method: str
    suite: str = "dynanav85"
    limit: int | None = None
    seed_offset: int = 0
    instruction: str | None = None
    """Only the episodes with this instruction kind ("none": without one)."""
    workers: int = 1
    video: bool = False
    no_people: bool = False
    out: str = "outputs/eval"
    judge_noise: float = 1.0
    """RECAST methods: the oracle judge's noise as a multiple of its documented defaults."""
    lag: str = "2-6"
    """RECAST methods: the judge's latency range in Δ, "min-max" (one number: fixed)."""
    no_route: bool = False
    """RECAST methods, ablation: no route memory (the MPC aims at the goal's straight line)."""
    overrides: tuple[str, ...] = ()
    """RECAST methods: "FIELD=VALUE" overrides of NavigatorConfig ("SECTION.FIELD=VALUE": its
    mpc, route, people or guard part)."""


def _typed(old: object, text: str, name: str, annotation: object = None) -> object:
    """`text` as the type of the field's current value `old`; "none" for a field whose type
    (`annotation`, the dataclass field's) admits None, and a float for a None-valued one."""
    optional = "None" in str(annotation)
    if optional and text.lower() == "none":
        return None
    if old is None and "float" in str(annotation):
        old = 0.0
    try:
        if isinstance(old, bool):
            if text.lower() not in ("true", "false", "1", "0"):
                raise ValueError(text)
            return text.lower() in ("true", "1")
        if isinstance(old, int):
            return int(text)
        if isinstance(old, float):
            return float(text)
        if isinstance(old, str):
            return text
    except ValueError:
        raise SystemExit(f"--set {name}: {text!r} is not a valid {type(old).__name__}") from None
    raise SystemExit(f"--set {name}: only bool, int, float and str fields (or None) can be set")


def navigator_config(overrides: tuple[str, ...]) -> NavigatorConfig:
    """NavigatorConfig with "FIELD=VALUE" / "SECTION.FIELD=VALUE" overrides, SECTION one of its
    dataclass-valued fields (acmap, mpc, route, people, guard, traffic; only their scalar fields); a
    clear error otherwise."""
    top: dict = {}
    nested: dict[str, dict] = {}
    base = NavigatorConfig()
    sections = {
        f.name: getattr(base, f.name)
        for f in dataclasses.fields(base)
        if dataclasses.is_dataclass(getattr(base, f.name))
    }
    for item in overrides:
        key, sep, text = item.partition("=")
        if not sep:
            raise SystemExit(f"--set takes FIELD=VALUE, got {item!r}")
        section, dot, name = key.partition(".")
        if dot:
            if section not in sections:
                raise SystemExit(f"--set {key}: no section {section!r}; valid: {', '.join(sections)}")
            cfg, target = sections[section], nested.setdefault(section, {})
        else:
            cfg, target, name = base, top, key
        fields = {f.name: f for f in dataclasses.fields(cfg)}
        if name not in fields:
            raise SystemExit(f"--set: {type(cfg).__name__} has no field {name!r}; valid: {', '.join(fields)}")
        target[name] = _typed(getattr(cfg, name), text, key, fields[name].type)
    try:
        for section, changes in nested.items():
            top[section] = dataclasses.replace(sections[section], **changes)
        return dataclasses.replace(base, **top)
    except (TypeError, ValueError) as err:
        raise SystemExit(f"--set: {err}") from err


def parse_lag(text: str) -> tuple[int, int]:
    """ "2-6" -> (2, 6); "3" -> (3, 3)."""
    try:
        parts = [int(p) for p in str(text).split("-")]
    except ValueError:
        raise SystemExit(f"--lag must be 'min-max' or one integer, got {text!r}") from None
    if len(parts) == 1:
        parts = parts * 2
    if len(parts) != 2 or not 1 <= parts[0] <= parts[1]:
        raise SystemExit(f"--lag must be 'min-max' with 1 <= min <= max, got {text!r}")
    return parts[0], parts[1]


def _run(job: tuple[EpisodeSpec, str, str | None, bool, dict]) -> dict:
    spec, method, video, no_people, kwargs = job
    if method in RECAST_METHODS:
        import torch

        torch.set_num_threads(1)  # one process per core (--workers)
    return run_episode(spec, method, video=video, remove_people=no_people, method_kwargs=kwargs)


def select_episodes(
    suite: str, offset: int = 0, limit: int | None = None, instruction: str | None = None
) -> list[EpisodeSpec]:
    """The suite's episodes (`suite_episodes`), only those of `instruction`'s kind when given
    ("none": the episodes without an instruction); an unknown kind is refused with the valid
    ones."""
    specs = suite_episodes(suite, offset, limit)
    if instruction is None:
        return specs
    kinds = sorted({str(s.instruction).lower() for s in suite_episodes(suite, offset)})
    if instruction not in kinds:
        raise SystemExit(f"unknown --instruction {instruction!r}; valid: {', '.join(kinds)}")
    return [s for s in specs if str(s.instruction).lower() == instruction]


RUN_FILE = "run.json"
"""The arguments that decide every episode's outcome, written into the output folder by the
first run there; a rerun with other ones is refused (its episodes would mix with these)."""


def run_identity(args: Args) -> dict:
    """What a run's episodes depend on: the method, the suite and offset, the people, and for
    RECAST methods the judge's noise and lag, the route ablation and the `--set` overrides.
    (`--limit`, `--instruction`, `--workers` and `--video` only choose or show episodes.)"""
    ident: dict = {
        "method": args.method,
        "suite": args.suite,
        "seed_offset": args.seed_offset,
        "no_people": args.no_people,
    }
    if args.method in RECAST_METHODS:
        ident.update(
            judge_noise=args.judge_noise,
            lag=list(parse_lag(args.lag)),
            no_route=args.no_route,
            overrides=list(args.overrides),
        )
    return ident


def load_finished(path: Path, ident: dict) -> dict[tuple[str, int], dict]:
    """The finished episodes of `path` (an episodes.jsonl being resumed), keyed by (family,
    index). A last line cut short by an interrupted write is dropped from the file (with a
    warning) so the next record starts on a line of its own; a malformed line anywhere else,
    or a record of another method or offset, is refused by its line number."""
    done: dict[tuple[str, int], dict] = {}
    if not path.exists():
        return done
    text = path.read_text()
    lines = text.split("\n")
    keep = len(text)
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            if n == len(lines):  # the last line, with no newline after it: a cut-short write
                keep = len(text) - len(line)
                log.warning("%s: dropping line %d, cut short by an interrupted run", path, n)
                break
            raise SystemExit(f"{path}: line {n} is not a JSON record; move the file aside to rerun") from None
        if (rec.get("method"), rec.get("offset"), rec.get("suite")) != (
            ident["method"],
            ident["seed_offset"],
            ident["suite"],
        ):
            raise SystemExit(
                f"{path}: line {n} holds method {rec.get('method')!r} on {rec.get('suite')!r} offset "
                f"{rec.get('offset')!r}, not {ident['method']!r} on {ident['suite']!r} offset "
                f"{ident['seed_offset']}: use another --out"
            )
        done[(rec["family"], rec["index"])] = rec
    if keep < len(text):
        with path.open("r+") as f:
            f.truncate(keep)
    return done


def main(args: Args) -> dict:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if args.method not in METHODS:
        raise SystemExit(f"unknown method {args.method!r}; valid: {', '.join(sorted(METHODS))}")
    if args.suite not in SUITES:
        raise SystemExit(f"unknown suite {args.suite!r}; valid: {', '.join(SUITES)}")
    if args.workers < 1:
        raise SystemExit("--workers must be >= 1")
    if args.limit is not None and args.limit < 1:
        raise SystemExit(f"--limit must be >= 1, got {args.limit}")
    kwargs: dict = {}
    if args.method in RECAST_METHODS:
        if not (math.isfinite(args.judge_noise) and args.judge_noise >= 0):
            raise SystemExit(f"--judge-noise must be a finite number >= 0, got {args.judge_noise}")
        kwargs = {"judge_noise": args.judge_noise, "lag": parse_lag(args.lag), "route": not args.no_route}
        if args.overrides:
            kwargs["config"] = navigator_config(tuple(args.overrides))
    else:
        given = [
            flag
            for flag, value, default in (
                ("--set", args.overrides, []),
                ("--judge-noise", args.judge_noise, Args.judge_noise),
                ("--lag", args.lag, Args.lag),
                ("--no-route", args.no_route, False),
            )
            if value != default
        ]
        if given:
            raise SystemExit(
                f"{', '.join(given)} apply to RECAST methods ({', '.join(RECAST_METHODS)}) only, "
                f"not to {args.method!r}"
            )
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise SystemExit(f"--out {out} is a file, not a folder")
    specs = select_episodes(args.suite, args.seed_offset, args.limit, args.instruction)
    if not specs:
        raise SystemExit(
            f"no episode of {args.suite} offset {args.seed_offset} is left after --limit={args.limit} "
            f"and --instruction={args.instruction}"
        )
    ident = run_identity(args)
    run_file = out / RUN_FILE
    if run_file.exists():
        try:
            known = json.loads(run_file.read_text())
        except json.JSONDecodeError:
            raise SystemExit(f"{run_file} is not JSON: move the folder aside or use another --out") from None
        if known != ident:
            diff = [
                f"{k}: {known.get(k)!r} there, {ident.get(k)!r} here"
                for k in sorted({*known, *ident})
                if known.get(k) != ident.get(k)
            ]
            raise SystemExit(f"{out} holds a run with other arguments ({'; '.join(diff)}): use another --out")
    path = out / "episodes.jsonl"
    done = load_finished(path, ident)  # resume: keep finished episodes of this very run
    try:
        check_frozen(args.suite)
    except RuntimeError as err:
        raise SystemExit(str(err)) from err
    out.mkdir(parents=True, exist_ok=True)
    run_file.write_text(json.dumps(ident, indent=1) + "\n")
    todo = [s for s in specs if (s.family, s.index) not in done]
    jobs = [
        (
            s,
            args.method,
            str(out / "videos" / f"{s.family}_{s.index:02d}.mp4") if args.video else None,
            args.no_people,
            kwargs,
        )
        for s in todo
    ]
    t0 = time.time()
    with path.open("a") as f:
        if args.workers == 1:
            results = map(_run, jobs)
            pool = None
        else:
            pool = mp.get_context("fork").Pool(args.workers, maxtasksperchild=4)
            results = pool.imap_unordered(_run, jobs)
        for rec in tqdm(results, total=len(jobs), desc=f"{args.method} on {args.suite}", file=sys.stderr):
            f.write(json.dumps(rec) + "\n")
            f.flush()
            done[(rec["family"], rec["index"])] = rec
        if pool is not None:
            pool.close()
            pool.join()
    wall = time.time() - t0
    recs = [done[(s.family, s.index)] for s in specs]
    summary = summarize(
        args.method, args.suite, args.seed_offset, recs, suite_hash(args.suite, args.seed_offset)
    )
    summary["frozen"] = args.suite in FROZEN
    summary["wall_seconds"] = wall
    summary["workers"] = args.workers
    summary["machine"] = machine_info()
    summary["no_people"] = args.no_people
    if args.instruction is not None:
        summary["instruction"] = args.instruction
    if kwargs:
        summary["method_kwargs"] = {
            k: list(v) if isinstance(v, tuple) else v for k, v in kwargs.items() if k != "config"
        }
        summary["overrides"] = list(args.overrides)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    (out / "summary.md").write_text(summary_markdown(summary))
    log.info(summary_markdown(summary))
    log.info(f"wrote {out / 'summary.json'} ({len(jobs)} episodes run in {wall:.0f} s)")
    return summary


def cli(argv: list[str] | None = None, description: str | None = None) -> Args:
    """The command line -> `Args` (also used by scripts that register a method of their own)."""
    p = argparse.ArgumentParser(
        description=description or __doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--method", required=True)
    p.add_argument("--suite", default=Args.suite)
    p.add_argument("--limit", type=int, default=None)
    p.add_argument("--seed-offset", dest="seed_offset", type=int, default=0)
    p.add_argument(
        "--instruction", default=None, help="only episodes of this instruction kind ('none': without one)"
    )
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--video", action="store_true")
    p.add_argument("--no-people", dest="no_people", action="store_true", help="remove all pedestrians")
    p.add_argument("--out", default=Args.out)
    p.add_argument(
        "--judge-noise",
        dest="judge_noise",
        type=float,
        default=Args.judge_noise,
        help="RECAST methods: oracle noise as a multiple of its defaults (0: off)",
    )
    p.add_argument("--lag", default=Args.lag, help="RECAST methods: judge latency in Δ, 'min-max'")
    p.add_argument(
        "--no-route", dest="no_route", action="store_true", help="RECAST methods: ablate the route memory"
    )
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="RECAST methods: override a NavigatorConfig field, or SECTION.FIELD of acmap, mpc, route, "
        "people, guard, traffic; repeatable",
    )
    return Args(**vars(p.parse_args(argv)))


if __name__ == "__main__":
    main(cli())
