"""The ``reglab`` command.

    reglab list [LAB] [--json]
    reglab run LAB [--scenario S] [--params P] [--set NAME=VALUE ...] [--seed N] [--duration T]
                   [--out FILE.rrd | --no-record] [--controller FILE.py:CLASS | MODULE:CLASS] [--json]
                   [--plant NAME=VALUE ...] [--initial STATE=VALUE ...] [--traceback] [--plot FILE.png]
    reglab plot LAB [the options of run but --out, --no-record] --out FILE.png|FILE.pdf|FILE.svg
    reglab check LAB [FILE.py[:CLASS]] [--task T] [--variations N] [--seed S] [--threshold F] [--json]
    reglab grade LAB SUBMISSIONS_DIR [--out grades.csv] [--task T] [--variations N] [--seed S] [--timeout T]
    reglab linearize LAB [--at OPERATING_POINT] [--dt DT] [--params P] [--set NAME=VALUE ...] [--json]
                         [--bode FILE.png] [--reduce]
    reglab demo [--out-dir DIR]

Exit status: 0 when the run's spec passes (or the command succeeded), 1 when a
run completed but its spec failed, 2 for bad input or a run that diverged (one
line on stderr saying what is wrong and what is accepted; never a traceback).
With ``--json`` exactly one JSON object goes to stdout; progress goes to stderr.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from reglab.errors import ReglabError

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    """argparse, but its errors are one line and exit 2 (argparse prints the usage too)."""

    def error(self, message: str) -> NoReturn:
        print(
            f"reglab: error: {message} (see 'reglab {self.prog.split()[-1]} --help')"
            if " " in self.prog
            else f"reglab: error: {message} (see 'reglab --help')",
            file=sys.stderr,
        )
        raise SystemExit(2)


_PLOT_FORMATS = ".png, .pdf or .svg, in an existing folder"


def _run_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments ``reglab run`` and ``reglab plot`` share: what runs, and how."""
    p.add_argument("lab")
    p.add_argument("--scenario", help="scenario name (the lab's default when omitted)")
    p.add_argument("--params", help="parameter set (the lab's default when omitted)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="set one parameter")
    p.add_argument("--seed", default="0", help="seed of the measurement noise (default 0)")
    p.add_argument("--duration", help="seconds to simulate (the scenario's when omitted)")
    p.add_argument(
        "--controller",
        metavar="FILE.py:CLASS",
        help="your controller class instead of the lab's (or MODULE:CLASS, e.g. reglab.controllers:PID)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    p.add_argument("--traceback", action="store_true", help="on a controller's error, print its whole trace")
    p.add_argument(
        "--plant",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="the true plant differs: a plant parameter the physics uses, which the controller is not told",
    )
    p.add_argument("--initial", action="append", default=[], metavar="STATE=VALUE", help="an initial state")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="reglab", description="reglab: MuJoCo labs for automatic control")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("list", help="the labs; with LAB, its ports, parameters, scenarios and operating points")
    p.add_argument("lab", nargs="?", help="one lab, in full: ports (name, unit, range, what), parameters, scenarios")
    p.add_argument("--json", action="store_true", help="print one JSON object")

    p = sub.add_parser("run", help="run a lab's scenario in closed loop and check its spec")
    _run_arguments(p)
    out = p.add_mutually_exclusive_group()
    out.add_argument("--out", metavar="FILE.rrd", help="recording path (default runs/LAB[-SCENARIO].rrd)")
    out.add_argument("--no-record", action="store_true", help="write no recording")
    p.add_argument("--plot", metavar="FILE.png", help=f"also plot the run to a file: {_PLOT_FORMATS}")
    live = p.add_mutually_exclusive_group()
    live.add_argument("--view", action="store_true", help="start a rerun viewer and stream the run to it live")
    live.add_argument(
        "--connect", metavar="ADDR", help="stream the run live to a running rerun viewer (PORT, HOST:PORT or URL)"
    )

    p = sub.add_parser("plot", help="run a lab's scenario as run does, without a recording, and plot it")
    _run_arguments(p)
    p.add_argument("--out", dest="plot", required=True, metavar="FILE.png", help=f"the plot: {_PLOT_FORMATS}")
    p.set_defaults(out=None, no_record=True)

    p = sub.add_parser("compare", help="two controllers on one scenario: a table side by side, one recording of both")
    p.add_argument("lab")
    for which in ("a", "b"):
        p.add_argument(which, metavar=which.upper(), help="default (the lab's own controller) or FILE.py:CLASS")
    p.add_argument("--scenario", help="scenario name (the lab's default when omitted)")
    p.add_argument("--params", help="parameter set (the lab's default when omitted)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="set one parameter")
    p.add_argument("--seed", default="0", help="seed of the measurement noise, the same for both (default 0)")
    p.add_argument("--duration", help="seconds to simulate (the scenario's when omitted)")
    out = p.add_mutually_exclusive_group()
    out.add_argument("--out", metavar="FILE.rrd", help="recording path (default runs/LAB[-SCENARIO]-A-vs-B.rrd)")
    out.add_argument("--no-record", action="store_true", help="write no recording")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    p.add_argument("--traceback", action="store_true", help="on a controller's error, print its whole trace")

    p = sub.add_parser("figures", help="regenerate the thesis's figures from reglab's runs, as PNGs")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for the PNGs (created)")
    p.add_argument("only", nargs="*", metavar="FIGURE", help="only these figures (a name or a thesis number: 3.4)")

    p = sub.add_parser("check", help="grade a controller on a task under variations of the plant it was not tuned on")
    p.add_argument("lab")
    p.add_argument(
        "controller", nargs="?", metavar="FILE.py[:CLASS]", help="the controller (the lab's own when omitted)"
    )
    p.add_argument("--task", help="the scenario whose spec grades it (the lab's default when omitted)")
    p.add_argument("--params", help="parameter set the controller is told of (the lab's default when omitted)")
    p.add_argument("--variations", default="10", help="how many variations (default 10)")
    p.add_argument("--seed", default="0", help="the check's seed: a teacher's own makes the variations secret")
    p.add_argument("--threshold", default="1", help="fraction of variations that must pass (default 1: all)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    p.add_argument("--traceback", action="store_true", help="on a controller's error, print its whole trace")

    p = sub.add_parser(
        "grade", help="grade every submission (.py) in a folder: reglab check on each, in its own process"
    )
    p.add_argument("lab")
    p.add_argument("submissions", metavar="SUBMISSIONS_DIR")
    p.add_argument("--out", default="grades.csv", metavar="FILE.csv|FILE.json", help="where the grades go")
    p.add_argument("--task", help="the scenario whose spec grades them (the lab's default when omitted)")
    p.add_argument(
        "--class", dest="class_name", metavar="CLASS", help="the class to grade (default: the one it defines)"
    )
    p.add_argument("--variations", default="10", help="variations per submission (default 10)")
    p.add_argument("--seed", default="0", help="the check's seed (keep a teacher's own seed secret)")
    p.add_argument("--timeout", default="300", help="wall-clock seconds per submission (default 300)")
    p.add_argument("--memory", default="4096", help="address space per submission, MB (default 4096)")
    p.add_argument("--json", action="store_true", help="also print the grades as one JSON object")

    p = sub.add_parser(
        "sweep", help="many runs of one scenario over a grid or random draws of parameters and noise seeds"
    )
    p.add_argument("lab")
    p.add_argument("--scenario", help="scenario name (the lab's default when omitted)")
    p.add_argument("--params", help="parameter set (the lab's default when omitted)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="fix one parameter")
    p.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="NAME=LO:HI:N",
        help="N values from LO to HI (both included); every combination of the grid axes runs. "
        "plant.NAME: the true plant only (the controller is not told)",
    )
    p.add_argument("--random", action="append", default=[], metavar="NAME=LO:HI", help="uniform draws (see --samples)")
    p.add_argument("--samples", help="number of random draws (with --random)")
    p.add_argument("--seeds", default="1", help="noise seeds per combination (default 1)")
    p.add_argument("--seed", default="0", help="the first noise seed and the random draws' seed (default 0)")
    p.add_argument("--controller", metavar="FILE.py:CLASS", help="your controller class instead of the lab's")
    p.add_argument("--duration", help="seconds to simulate (the scenario's when omitted)")
    p.add_argument("--workers", default="1", help="processes (local) or Ray tasks in flight (default 1)")
    p.add_argument("--executor", default="local", choices=["local", "ray"], help="where chunks run (default local)")
    p.add_argument("--address", help="a Ray cluster's address (with --executor ray; a local Ray when omitted)")
    p.add_argument("--chunk", default="256", help="members per lock-step batch (default 256)")
    p.add_argument("--out", metavar="FILE.parquet|FILE.csv", help="write the results table, one row per member")
    p.add_argument("--plot", metavar="FILE.png", help=f"a picture of the sweep: {_PLOT_FORMATS}")
    p.add_argument("--json", action="store_true", help="print one JSON object (summary and every row)")
    p.add_argument("--yes", action="store_true", help="run a sweep of more than 100,000 members")

    p = sub.add_parser("linearize", help="linearize a lab's model at an operating point")
    p.add_argument("lab")
    p.add_argument("--at", metavar="OPERATING_POINT", help="operating point (the lab's first when omitted)")
    p.add_argument("--dt", help="sample time in s for a discrete model (continuous when omitted)")
    p.add_argument("--params", help="parameter set (the lab's default when omitted)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="set one parameter")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--bode", metavar="FILE.png", help="also write a Bode plot, one curve per input-output pair")
    p.add_argument(
        "--reduce", action="store_true", help="also print the reduced models' A, B, C, D (minimal; without fast modes)"
    )

    p = sub.add_parser("demo", help="run every lab's default scenario, record each under runs/")
    p.add_argument("--out-dir", default="runs", help="directory for the recordings (default runs)")
    return parser


def _overrides(items: Sequence[str], option: str = "--set") -> dict[str, str]:
    overrides = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise ReglabError(f"malformed {option} {item!r}: use NAME=VALUE, e.g. {option} m=2.0")
        overrides[name.strip()] = value.strip()
    return overrides


def _number_of(text: str, option: str) -> float:
    from reglab.validation import number

    return number(text, option)


def _controller_spec(text: str | None) -> str | None:
    """``FILE.py`` alone names the one controller class the file defines: ``FILE.py:CLASS``."""
    if text is None or ":" in text or not text.endswith(".py"):
        return text
    from reglab.simulation.connection import only_controller_class

    return f"{text}:{only_controller_class(text)}"


def _cmd_grade(args: argparse.Namespace) -> int:
    from reglab.teaching.grade import grade, grades_path, write_grades

    grades_path(args.out)
    grades = grade(
        args.lab,
        args.submissions,
        task=args.task,
        class_name=args.class_name,
        variations=int(_number_of(args.variations, "--variations")),
        seed=_seed(args.seed),
        timeout=_number_of(args.timeout, "--timeout"),
        memory=_number_of(args.memory, "--memory"),
    )
    write_grades(grades, args.out)
    if args.json:
        print(_dump({"lab": args.lab, "grades": [g.to_dict() for g in grades]}))
    else:
        passed = sum(g.passed for g in grades)
        print(f"{passed}/{len(grades)} submissions passed; grades in {args.out}")
    return 0


def _whole(text: str, option: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise ReglabError(f"{option} must be a whole number; got {text!r}") from None


def _cmd_sweep(args: argparse.Namespace) -> int:
    from reglab.plots.time_series import check_plot_path
    from reglab.sweeps.study import check_results_path, parse_grid, parse_random, sweep

    grid = dict(parse_grid(g) for g in args.grid)
    random = dict(parse_random(r) for r in args.random)
    out = check_results_path(args.out) if args.out else None  # before anything runs
    plot = check_plot_path(args.plot) if args.plot else None
    result = sweep(
        args.lab,
        scenario=args.scenario,
        params=args.params,
        overrides=_overrides(args.set),
        grid=grid,
        random=random,
        samples=_whole(args.samples, "--samples") if args.samples is not None else None,
        seeds=_whole(args.seeds, "--seeds"),
        seed=_seed(args.seed),
        controller=_controller_spec(args.controller),
        duration=_seconds(args.duration, "--duration"),
        workers=_whole(args.workers, "--workers"),
        executor=args.executor,
        address=args.address,
        chunk=_whole(args.chunk, "--chunk"),
        confirm=args.yes,
        progress=not args.json,
    )
    if out is not None:
        result.write(out)
    if plot is not None:
        result.plot(plot)
    if args.json:
        print(_dump(result.to_dict()))
    else:
        print(result.summary())
        for what, where in (("results", out), ("picture", plot)):
            if where is not None:
                print(f"  {what}: {where}")
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    from reglab.teaching.check import check

    variations = int(_number_of(args.variations, "--variations"))
    result = check(
        args.lab,
        _controller_spec(args.controller),
        task=args.task,
        variations=variations,
        seed=_seed(args.seed),
        threshold=_number_of(args.threshold, "--threshold"),
        params=args.params,
        progress=not args.json,
    )
    print(_dump(result.to_dict()) if args.json else result.table())
    return 0 if result.passed else 1


def _seed(text: str) -> int:
    from reglab.validation import seed

    try:
        value = int(text)
    except ValueError:
        raise ReglabError(f"--seed must be a non-negative integer; got {text!r}") from None
    return seed(value, "--seed")


def _seconds(text: str | None, option: str) -> float | None:
    if text is None:
        return None
    try:
        return float(text)
    except ValueError:
        raise ReglabError(f"{option} must be a number of seconds; got {text!r}") from None


def _dump(obj: Any) -> str:
    def clean(x):
        if isinstance(x, float) and not math.isfinite(x):
            return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, list | tuple):
            return [clean(v) for v in x]
        return x

    return json.dumps(clean(obj), allow_nan=False)


def _table(rows: Sequence[Sequence[str]], indent: str = "    ") -> list[str]:
    """Rows of text as left-aligned columns."""
    width = [max(len(r[i]) for r in rows) for i in range(len(rows[0]) - 1)]
    return [indent + "  ".join(f"{c:<{w}}" for c, w in zip(r[:-1], width, strict=True)) + "  " + r[-1] for r in rows]


def _cmd_list(args: argparse.Namespace) -> int:
    from reglab.model.registry import lab_names, load_lab
    from reglab.teaching.pages import describe as _describe

    if args.lab is None:
        entries = [_describe(load_lab(name)) for name in lab_names()]
        if args.json:
            print(_dump({"labs": entries}))
            return 0
        for e in entries:
            scenarios = ", ".join(f"{s}{' (default)' if s == e['default_scenario'] else ''}" for s in e["scenarios"])
            print(f"{e['name']}: {e['title']}")
            print(f"    scenarios: {scenarios}")
            sets = list(e["parameter_sets"])
            default = f" (default {e['default_parameter_set']})" if len(sets) > 1 else ""
            print(f"    parameter sets: {', '.join(sets)}{default}")
        print("reglab list LAB shows one lab's ports, parameters, scenarios and operating points")
        return 0
    e = _describe(load_lab(args.lab))
    if args.json:
        print(_dump(e))
        return 0
    print(f"{e['name']}: {e['title']}")
    for kind in ("inputs", "outputs", "references", "states"):
        ports = e["ports"][kind]
        print(f"  {kind}" + ("" if ports else ": none"))
        if ports:
            rows = [("name", "unit", "range", "what")]
            for port in ports:
                what = port["description"]
                if kind == "inputs":
                    absolute = port["variable"] == "absolute"
                    what += " (absolute)" if absolute else f" (deviation from {port['operating_value']:g})"
                if kind == "outputs" and port["noise_width"]:
                    what += f" (noise uniform, width {port['noise_width']:g})"
                rows.append((port["name"], port["unit"] or "-", port["range"], what))
            print("\n".join(_table(rows)))
    print("  parameters (--set NAME=VALUE)")
    for group, infos in e["parameters"].items():
        if infos:
            print(f"    {group}")
            rows = [
                (
                    i["name"],
                    f"{i['default']:g}" if isinstance(i["default"], float) else str(i["default"]),
                    i["accepted"],
                    i["description"],
                )
                for i in infos
            ]
            print("\n".join(_table([("name", "default", "accepted", "what"), *rows], "      ")))
    print("  parameter sets (--params)")
    for name, values in e["parameter_sets"].items():
        changes = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in values.items())
        default = " (default)" if name == e["default_parameter_set"] else ""
        print(f"    {name}{default}: {changes or 'the defaults'}")
    print("  scenarios (--scenario)")
    for name, description in e["scenarios"].items():
        print(f"    {name}{' (default)' if name == e['default_scenario'] else ''}: {description}")
    print("  operating points (reglab linearize --at)")
    for name, description in e["operating_points"].items():
        print(f"    {name}: {description}")
    print("  metrics")
    print("\n".join(_table([(m["name"], m["unit"] or "-", m["description"]) for m in e["metrics"]])))
    return 0


def _recording(text: str) -> Path:
    """An ``--out`` path, checked (an empty one is refused, not taken for the default)."""
    from reglab.recording.recorder import recording_path

    if not text.strip():
        raise ReglabError("--out '' is empty; give a file name ending in .rrd, or --no-record")
    return recording_path(text)  # its suffix and folder checked before anything is simulated


def _default_recording(lab: str, scenario: str | None, default_scenario: str, controller: str | None) -> Path:
    """``runs/LAB[-SCENARIO][-CLASS].rrd``: a run of one's own controller never overwrites the lab's reference."""
    name = lab if scenario in (None, default_scenario) else f"{lab}-{scenario}"
    if controller:
        name += "-" + controller.rpartition(":")[2]
    return Path("runs") / f"{name}.rrd"


def _viewer(args) -> str | None:
    """The live viewer's URL for --view / --connect (checked before anything is simulated), or None."""
    from reglab.recording.live import spawn_viewer, viewer_address, wait_for_viewer

    if getattr(args, "view", False):
        return spawn_viewer()
    if getattr(args, "connect", None):
        url = viewer_address(args.connect)
        wait_for_viewer(url, timeout=1.0)
        return url
    return None


def _cmd_run(args) -> int:
    from reglab.errors import ControllerError, DivergenceError
    from reglab.model.registry import load_lab
    from reglab.simulation.run import run

    plot = None
    if args.plot is not None:
        from reglab.plots.time_series import check_plot_path, plot_run

        plot = check_plot_path(args.plot)
    lab = load_lab(args.lab, args.params, _overrides(args.set))
    seed = _seed(args.seed)
    duration = _seconds(args.duration, "--duration")
    out = (
        None
        if args.no_record
        else _recording(args.out)
        if args.out is not None
        else _default_recording(lab.name, args.scenario, lab.default_scenario, args.controller)
    )
    plant = _overrides(args.plant, "--plant")
    initial = {
        name: _number_of(value, f"--initial {name}") for name, value in _overrides(args.initial, "--initial").items()
    }
    viewer = _viewer(args)
    try:
        result = run(
            lab,
            args.scenario,
            seed=seed,
            duration=duration,
            controller=args.controller,
            out=out,
            progress=True,
            plant=plant or None,
            initial=initial or None,
            viewer=viewer,
        )
    except (DivergenceError, ControllerError) as exc:
        kept = exc.trajectory
        samples = 0 if kept is None else len(kept)
        where = f"; the {samples} samples before it are in {out}" if out is not None and samples else ""
        raise ReglabError(f"{exc}{where}").caused_by(exc.original or exc) from None
    if plot is not None:
        plot_run(result, plot, lab=lab)
    if args.json:
        print(_dump({**result.to_dict(), **({"plot": str(plot)} if plot is not None else {})}))
    else:
        print(result.table())
        if out is not None:
            print(f"recording: {out}  (open it with: rerun {out})")
        if plot is not None:
            print(f"plot: {plot}")
    return 0 if result.passed else 1


def _cmd_compare(args) -> int:
    from reglab.model.registry import load_lab
    from reglab.simulation.connection import load_controller_class
    from reglab.teaching.compare import DEFAULT, compare

    lab = load_lab(args.lab, args.params, _overrides(args.set))
    seed = _seed(args.seed)
    duration = _seconds(args.duration, "--duration")
    # The classes are loaded first, so a typo in the second costs no simulation of the first.
    controllers = [None if c == DEFAULT else load_controller_class(_controller_spec(c) or c) for c in (args.a, args.b)]
    names = [DEFAULT if c is None else c.__name__ for c in controllers]
    scenario = args.scenario if args.scenario and args.scenario != lab.default_scenario else None
    default_out = Path("runs") / f"{lab.name}{'-' + scenario if scenario else ''}-{names[0]}-vs-{names[1]}.rrd"
    out = None if args.no_record else _recording(args.out) if args.out is not None else default_out
    result = compare(
        lab,
        DEFAULT if controllers[0] is None else controllers[0],
        DEFAULT if controllers[1] is None else controllers[1],
        scenario=args.scenario,
        seed=seed,
        duration=duration,
        out=out,
        progress=True,
    )
    if args.json:
        print(_dump(result.to_dict()))
    else:
        print(result.table())
        if out is not None:
            print(f"recording: {out}  (open it with: rerun {out})")
    return 0


def _cmd_figures(args) -> int:
    from reglab.plots.thesis_figures import write_figures

    written = write_figures(args.out, args.only, progress=lambda text: print(f"reglab: {text}", file=sys.stderr))
    for path, caption in written.values():
        print(f"{path}\n    {caption}")
    return 0


def _cmd_linearize(args) -> int:
    import numpy as np

    from reglab.analysis import bode_figure, linear_report, soft_constraint_modes
    from reglab.model.registry import load_lab

    lab = load_lab(args.lab, args.params, _overrides(args.set))
    dt = _seconds(args.dt, "--dt")
    sys_ = lab.linearize(args.at, dt=dt)
    point = lab.operating_point(args.at)

    def units(ports, labels) -> list[str]:
        by_name = {port.name: port.unit for port in ports}
        return [by_name.get(label, "") for label in labels]

    input_units = units(lab.inputs, sys_.input_labels)
    output_units = units(lab.outputs, sys_.output_labels)
    report = linear_report(
        sys_,
        input_units=input_units,
        output_units=output_units,
        state_units=units(lab.states, sys_.state_labels),
        constraints=soft_constraint_modes(lab.model) if lab.model is not None else (),
    )
    bode = None
    if args.bode is not None:
        try:
            bode = bode_figure(
                sys_,
                args.bode,
                input_units=input_units,
                output_units=output_units,
                title=f"{lab.name} linearized at {point.name or 'default'}",
            )
        except ReglabError as exc:
            raise ReglabError(f"--bode {args.bode}: {exc}") from None
    data = {
        "lab": lab.name,
        "params": lab.params.as_dict(),
        "operating_point": point.to_dict(lab.model),
        "dt": dt if dt is None else float(sys_.dt),
        "states": list(sys_.state_labels),
        "inputs": list(sys_.input_labels),
        "outputs": list(sys_.output_labels),
        "A": np.asarray(sys_.A).tolist(),
        "B": np.asarray(sys_.B).tolist(),
        "C": np.asarray(sys_.C).tolist(),
        "D": np.asarray(sys_.D).tolist(),
        **report.to_dict(),
        "bode": None if bode is None else bode.to_dict(),
    }
    if args.json:
        print(_dump(data))
        return 0
    kind = "continuous" if dt is None else f"discrete, dt = {data['dt']:g} s"
    print(f"{lab.name} linearized at {point.name or 'default'} ({kind}); parameters {lab.parameter_set}")
    with np.printoptions(precision=6, suppress=True, linewidth=120):
        for key, rows, cols in (
            ("A", "states", "states"),
            ("B", "states", "inputs"),
            ("C", "outputs", "states"),
            ("D", "outputs", "inputs"),
        ):
            print(f"{key}  (rows: {', '.join(data[rows])}; columns: {', '.join(data[cols])})")
            print(np.asarray(data[key]))
    print(report.text(reduced=args.reduce))
    if bode is not None:
        skipped = ", ".join(f"{i} -> {o}" for i, o in bode.skipped)
        print(
            f"Bode plot: {bode.path} ({len(bode.pairs)} of {len(bode.pairs) + len(bode.skipped)} input-output pairs,"
            f" {bode.omega[0]:g} to {bode.omega[1]:g} rad/s"
            + (f"; zero gain everywhere, not drawn: {skipped})" if skipped else ")")
        )
    return 0


def _cmd_demo(args) -> int:
    from reglab.model.registry import lab_names, load_lab
    from reglab.simulation.run import run

    out_dir = Path(args.out_dir)
    all_passed = True
    for name in lab_names():
        lab = load_lab(name)
        result = run(lab, out=out_dir / f"{name}.rrd", progress=True)
        print(result.table())
        print(f"recording: {result.recording}\n")
        all_passed &= result.passed
    print("every lab's spec passed" if all_passed else "SOME SPECS FAILED")
    print(f"open a recording with: rerun {out_dir}/pendulum.rrd   (headless: rerun --serve-web {out_dir}/pendulum.rrd)")
    return 0 if all_passed else 1


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``reglab`` command; returns the exit status."""
    args = _parser().parse_args(argv)
    commands = {
        "list": _cmd_list,
        "run": _cmd_run,
        "plot": _cmd_run,
        "compare": _cmd_compare,
        "figures": _cmd_figures,
        "check": _cmd_check,
        "grade": _cmd_grade,
        "sweep": _cmd_sweep,
        "linearize": _cmd_linearize,
        "demo": _cmd_demo,
    }
    try:
        from reglab.threads import one_blas_thread

        with one_blas_thread():
            return commands[args.command](args)
    except ReglabError as exc:
        if getattr(args, "traceback", False):
            traceback.print_exception(exc.original or exc, file=sys.stderr)
        print(f"reglab: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("reglab: interrupted", file=sys.stderr)
        return 130


def _terminated(signum: int, frame: Any) -> None:
    # SIGTERM (a job killed by a scheduler, a grader's timeout) ends a run as Ctrl-C does: what was simulated
    # is kept, the recording gets its footer.
    raise KeyboardInterrupt


def entry() -> NoReturn:
    signal.signal(signal.SIGTERM, _terminated)
    try:
        status = main()
    except KeyboardInterrupt:  # before a command's own handler is in place (while the modules load)
        print("reglab: interrupted", file=sys.stderr)
        status = 130
    except BrokenPipeError:
        # The reader went away (`reglab run ... | head`): no traceback; Python's flush at exit must not
        # meet the closed pipe again, so stdout is pointed at /dev/null.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        status = 141  # 128 + SIGPIPE, what a shell reports for a command killed by a closed pipe
    sys.exit(status)


if __name__ == "__main__":
    entry()
