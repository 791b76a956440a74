"""The ``zora`` command: list, run, info, validate and export models.

Exit status: 0 done; 1 the simulation failed (diverged, degenerate, not settled, every
run of a sweep failed); 2 bad input (unknown model, bad parameter, unreadable file, an
address the GUI cannot serve on); 3 an error in Python code that ran (a model file's, or
a bug in zora); 130 interrupted. Errors are one line on stderr, never a traceback;
``--traceback`` (or ``ZORA_DEBUG=1``) shows the traceback behind one. Results go to
stdout (``--json``: one JSON object); progress and diagnostics to stderr.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Callable, Sequence
from typing import Any, NoReturn

EXIT_FAILED = 1
EXIT_USAGE = 2
EXIT_CODE = 3
TRACEBACK_HELP = "show the Python traceback behind an error (or ZORA_DEBUG=1)"


class UsageError(Exception):
    """Bad input from the user: reported in one line, exit status 2."""


def _color(text: str, code: str, stream: Any) -> str:
    if os.environ.get("NO_COLOR") or not stream.isatty():
        return text
    return f"\033[{code}m{text}\033[0m"


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def _json_safe(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if hasattr(value, "tolist"):
        return value.tolist()
    return value


def _print_targets(targets: list[Any], metrics: dict[str, Any]) -> None:
    """The model's targets, each met, NOT MET or - (not measured)."""
    if targets:
        print("targets:")
        for t in targets:
            met = t.met(metrics)
            print(f"  {t!s:34} {'-' if met is None else 'met' if met else 'NOT MET'}")


def _print_summary(title: str, rows: dict[str, Any]) -> None:
    print(title)
    width = max((len(k) for k in rows), default=0)
    for key, value in rows.items():
        print(f"  {key:<{width}}  {_fmt(value)}")


# -- commands -----------------------------------------------------------------------------


def cmd_list(args: argparse.Namespace) -> int:
    from zora.apps.catalog import CATALOG

    width = max(len(n) for n in CATALOG)
    for name, entry in CATALOG.items():
        print(f"{name:<{width}}  {entry.description}")
    return 0


def _progress(total: int, enabled: bool) -> tuple[Callable[[int], None] | None, Callable[[], None]]:
    if not enabled:
        return None, lambda: None
    from tqdm import tqdm

    bar = tqdm(total=total, unit="step", file=sys.stderr, dynamic_ncols=True, leave=False)
    last = [0]

    def update(done: int) -> None:
        if done - last[0] >= 50:
            bar.update(done - last[0])
            last[0] = done

    return update, bar.close


def cmd_run(args: argparse.Namespace) -> int:
    import signal

    from zora.core.errors import ModelDegenerate, SimulationDiverged
    from zora.io import save

    if args.steps is None and not args.until_stable:
        args.steps = 1000
    if args.checkpoint_every is not None and not args.out:
        raise UsageError("--checkpoint-every needs --out")
    name, model, noted = _build(args)
    if args.checkpoint_every:
        every = args.checkpoint_every
        model.on_step(lambda m: save(m, args.out) if m.step_count % every == 0 else None)
    total = args.steps if args.steps is not None else args.max_steps
    progress, close = _progress(total, sys.stderr.isatty() and not args.quiet)
    interrupted = [False]

    def on_sigint(signum: int, frame: Any) -> None:
        if interrupted[0]:
            raise KeyboardInterrupt
        interrupted[0] = True  # finish the step under way, then save and stop

    previous = signal.signal(signal.SIGINT, on_sigint)
    try:
        result = model.run(steps=args.steps, until_stable=args.until_stable,
                           tolerance=args.tolerance, max_steps=args.max_steps,
                           progress=progress, stop=lambda: interrupted[0])
    except ModelDegenerate as exc:
        close()
        kept = f"; {args.out} was not written" if args.out else ""
        print(f"zora run: {name}: {exc}{kept}", file=sys.stderr)
        return EXIT_FAILED
    except SimulationDiverged as exc:
        close()
        kept = ""
        if args.out:
            save(model, args.out)
            kept = f"; the last good state (step {model.step_count}) is in {args.out}"
        print(f"zora run: {name}: {exc}{kept}", file=sys.stderr)
        return EXIT_FAILED
    finally:
        signal.signal(signal.SIGINT, previous)
        close()
    if args.out:
        save(model, args.out)
    if interrupted[0]:
        where = f"; state saved to {args.out}" if args.out else ""
        print(f"zora run: {name}: interrupted at step {model.step_count}{where}",
              file=sys.stderr)
        return 130
    summary = {
        "model": name,
        "steps_run": result.steps,
        "stable": result.stable if args.until_stable else None,
        "wall_time_s": result.wall_seconds,
        "steps_per_s": result.steps_per_second,
        **model.metrics(),
    }
    if args.out:
        summary["saved"] = args.out
    targets = model.targets()
    if args.json:
        summary["targets"] = [{"target": str(t), "met": t.met(summary)} for t in targets]
        print(json.dumps({k: _json_safe(v) for k, v in summary.items()}))
    else:
        if args.until_stable and not result.stable:
            print(f"zora run: {name}: not settled after {result.steps} steps "
                  f"(raise --max-steps or --tolerance)", file=sys.stderr)
        _print_summary(f"{name}: {'settled' if result.stable else 'ran'} "
                       f"{result.steps} steps", summary)
        _print_targets(targets, summary)
    for note in model.notes():  # advice that the run's result gives (settled frames)
        if note not in noted:
            print(f"zora run: note: {note}", file=sys.stderr)
    return 0 if (result.stable or not args.until_stable) else EXIT_FAILED


def cmd_sweep(args: argparse.Namespace) -> int:
    from pathlib import Path

    from zora.apps.catalog import load_factory, parse_overrides
    from zora.sweep import Sweep, parse_vary, run_sweep

    out = args.resume or args.out
    if not out:
        raise UsageError("sweep needs --out DIR (or --resume DIR)")
    if args.out and args.resume and Path(args.out) != Path(args.resume):
        raise UsageError("give --out or --resume, not two different folders")
    if not args.model.endswith(".xml"):
        load_factory(args.model)  # an unknown model fails here, before any worker starts
    fixed = parse_overrides(args.set)
    for option in ("habitat", "scene"):
        if getattr(args, option):
            fixed[option] = getattr(args, option)
    if args.resume and not args.vary:  # continue the sweep as sweep.json planned it
        sweep = Sweep.from_folder(Path(out))
        sweep.max_runs = args.max_runs
        if sweep.model != args.model:
            raise UsageError(f"--resume {out}: that sweep is of {sweep.model}, not "
                             f"{args.model}")
    else:
        sweep = Sweep(args.model, [parse_vary(v) for v in args.vary], Path(out),
                      args.samples, args.seed, fixed, args.steps, args.max_steps,
                      args.time_limit, args.max_runs)
    sweep.check()  # every name and value, before anything is written or run
    planned = len(sweep.variants())
    if args.samples and planned < args.samples:
        print(f"zora sweep: note: {args.samples} samples give {planned} different variants; "
              f"each runs once", file=sys.stderr)
    records = run_sweep(sweep, workers=args.workers, scheduler=args.scheduler,
                        resume=bool(args.resume), show_progress=not args.quiet and None)
    failed = [r for r in records.values() if r["status"] != "done"]
    print(f"{len(records)} runs: {len(records) - len(failed)} done, {len(failed)} failed; "
          f"{Path(out) / 'index.html'}")
    for rec in failed:
        print(f"  {rec['id']}: {rec['status']}: {rec['error']}", file=sys.stderr)
    aiming = [r for r in records.values() if r["status"] == "done" and "targets" in r["metrics"]]
    if aiming:  # the runs to look at first: those at every figure the model aims for
        every = sorted(r["id"] for r in aiming
                       if r["metrics"]["targets_met"] == r["metrics"]["targets"])
        shown = ", ".join(every[:10]) + (f" and {len(every) - 10} more" if len(every) > 10
                                          else "")
        print(f"{len(every)} of {len(aiming)} runs meet every target"
              f"{': ' + shown if every else ''}")
    return EXIT_FAILED if records and len(failed) == len(records) else 0


def cmd_view(args: argparse.Namespace) -> int:
    import importlib.util

    if importlib.util.find_spec("viser") is None:
        raise UsageError("the GUI needs the view extra: pip install 'zora-toolbox[view]'")
    from zora.view.address import AddressError, check_address

    try:  # before the model is built: a wrong address is found at once
        check_address(args.host, args.port, next_free=args.next_free_port)
    except AddressError as exc:
        raise UsageError(str(exc)) from None
    from zora.view import serve

    name, model, _ = _build(args)
    return serve(model, host=args.host, port=args.port, paused=args.paused,
                 steps_per_frame=args.steps_per_frame, title=name, lighting=args.lighting)


def _validate_plan(path: str) -> int:
    """Read a habitat (DXF, or JSON with a slab) or a scene (any other JSON) as a run
    would, print its notes and ok; a file that cannot be used raises its one-line error."""
    from zora.apps.twister import habitat

    if path.lower().endswith(".dxf"):
        kind, notes = "habitat", habitat.read_dxf(path).notes
    else:
        from zora.apps.quadmesher import scene
        from zora.core.errors import ZoraError
        from zora.io.jsonread import read_json

        data = read_json(path, ZoraError)
        if isinstance(data, dict) and "slab" in data:
            kind, notes = "habitat", habitat.from_dict(data, path).notes
        else:
            kind, notes = "scene", scene.from_dict(data, path).notes()
    for note in notes:
        print(f"zora validate: note: {note}", file=sys.stderr)
    print(f"ok ({kind})")
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    from zora.io import validate_file

    if args.file.lower().endswith((".json", ".dxf")):
        return _validate_plan(args.file)
    problems = validate_file(args.file)
    if not problems:
        print("ok")
        return 0
    for problem in problems:
        print(problem, file=sys.stderr)
    return EXIT_USAGE


def _same_file(a: str, b: str) -> bool:
    from pathlib import Path

    try:
        return Path(a).resolve() == Path(b).resolve() or \
            (Path(b).exists() and os.path.samefile(a, b))
    except OSError:
        return False


def cmd_export(args: argparse.Namespace) -> int:
    from zora.io.exporters import export
    from zora.io.xslt import resolve_stylesheet, shipped_stylesheets

    if args.list:
        from zora.io.exporters.registry import listing

        print("formats (--to):")
        for name, entries in listing().items():
            for k, entry in enumerate(entries):
                print(f"  {name if k == 0 else '':<11} {entry.description}")
                for option in entry.options:
                    unit = f" {option.unit}" if option.unit else ""
                    print(f"  {'':<11}   --opt {option.name}=... {option.doc} "
                          f"(default {option.default}{unit})")
        print("stylesheets (--xsl NAME or a path):")
        for name, path in shipped_stylesheets().items():
            print(f"  {name:<14} {path}")
        return 0
    if not args.file or not args.output or bool(args.to) == bool(args.xsl):
        raise UsageError("export needs FILE, -o OUTPUT and one of --to FORMAT or --xsl SHEET")
    if _same_file(args.file, args.output):
        raise UsageError(f"-o {args.output}: is the input file; the export would replace the "
                         f"saved model (give another name)")
    if args.xsl:
        from zora.io import load
        from zora.io.atomic import write_atomic
        from zora.io.xslt import transform

        load(args.file)  # the input must be a valid model file, checked in full
        data = transform(args.file, resolve_stylesheet(args.xsl))
        write_atomic(args.output, lambda stream: stream.write(data))
    else:
        from zora.apps.catalog import parse_overrides
        from zora.io import load

        model = load(args.file)
        options = parse_overrides(args.opt, "--opt")
        try:
            summary = export(model, args.to, args.output, options)
        except KeyError as exc:
            raise UsageError(exc.args[0]) from None
        if summary:
            print(summary)
        for note in model.notes():
            print(f"zora export: note: {note}", file=sys.stderr)
    print(f"wrote {args.output}", file=sys.stderr)
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    import zora
    from zora.apps.catalog import CATALOG

    if args.model:
        from zora.core.describe import describe_component, format_component

        name, model, _ = _build(args)
        metrics = model.metrics()
        targets = model.targets()
        tree = describe_component(model)
        step = model.step_summary()
        if args.json:
            key = "file" if args.model.endswith(".xml") else "spec"
            print(json.dumps({key: args.model, "model": model.name,
                              **{k: _json_safe(v) for k, v in metrics.items()},
                              "time_step": {k: _json_safe(v) for k, v in step.items()},
                              "targets": [{"target": str(t), "met": t.met(metrics)}
                                          for t in targets],
                              "components": tree}))
        else:
            _print_summary(f"{name}: {model.name}", metrics)
            print("time step (s, per substep):")
            for key, value in step.items():
                print(f"  {key:19} {value if isinstance(value, str) else f'{value:.4g}'}")
            _print_targets(targets, metrics)
            print("components (name = value  (kind, unit, range)  doc):")
            print("\n".join(format_component(tree, 1)))
        return 0

    info = {
        "version": zora.__version__,
        "models": {n: m.description for n, m in CATALOG.items()},
        "docs": "docs/architecture.md and README.md in the source tree; "
                "python -c 'import zora; help(zora)'",
        "integrators": list(zora.INTEGRATORS),
    }
    if args.json:
        print(json.dumps(info))
        return 0
    print(f"zora {info['version']}")
    print("models:")
    for name, desc in info["models"].items():
        print(f"  {name}  {desc}")
    print(f"integrators: {', '.join(info['integrators'])}")
    print(f"docs: {info['docs']}")
    return 0


# -- parser -------------------------------------------------------------------------------


def _at_least(low: int) -> Callable[[str], int]:
    """An argparse type: an integer of at least ``low``."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"{value} is below {low}")
        return value
    return parse


def _positive(text: str) -> float:
    """An argparse type: a finite number above zero."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"{text} must be a finite number above 0")
    return value


def _model_options(p: argparse.ArgumentParser) -> None:
    """The options that shape the model ``run`` and ``view`` build (see ``_build``)."""
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override a model parameter or a component property (repeatable)")
    p.add_argument("--seed", type=int, help="seed of the model's random generator")
    p.add_argument("--habitat", metavar="PLAN", help="twister: a habitat file (.json or .dxf)")
    p.add_argument("--scene", metavar="SCENE", help="quadmesher: a scene file (.json)")


def _build(args: argparse.Namespace) -> tuple[str, Any, list[str]]:
    """The model named by ``args.model`` with the ``_model_options`` applied, and the
    notes on it that were printed."""
    from zora.apps.catalog import build_model, parse_overrides

    overrides = parse_overrides(args.set)
    for option in ("habitat", "scene"):
        if getattr(args, option):
            overrides[option] = getattr(args, option)
    name, model = build_model(args.model, overrides, seed=args.seed)
    notes = model.notes()
    for note in notes:
        print(f"zora {args.command}: note: {note}", file=sys.stderr)
    return name, model, notes


class _Parser(argparse.ArgumentParser):
    """argparse's parser with its errors in one line (``--help`` shows the usage)."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    from zora._version import __version__
    from zora.sweep.plan import MAX_RUNS

    parser = _Parser(
        prog="zora", description="Self-organising, agent-based simulations for design.",
        epilog="exit status: 0 done; 1 the simulation failed (diverged, degenerate, not "
               "settled, every sweep run failed); 2 bad input; 3 an error in Python code "
               "(a model file's, or a bug); 130 interrupted")
    parser.add_argument("--version", action="version", version=f"zora {__version__}")
    parser.add_argument("--traceback", action="store_true", help=TRACEBACK_HELP)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    common = _Parser(add_help=False)
    common.add_argument("--traceback", action="store_true", default=argparse.SUPPRESS,
                        help=TRACEBACK_HELP)

    def subcommand(name: str, **kwargs: Any) -> argparse.ArgumentParser:
        return sub.add_parser(name, parents=[common], **kwargs)  # --traceback everywhere

    p = subcommand("list", help="the models that ship")
    p.set_defaults(func=cmd_list)

    p = subcommand("run", help="run a model headless and print a summary")
    p.add_argument("model", help="a shipped model's name, path/to/file.py:function, or a "
                                 "saved state.xml to continue")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--steps", type=_at_least(0), help="number of steps (default 1000)")
    mode.add_argument("--until-stable", action="store_true",
                      help="run until the kinetic energy per body stays below --tolerance")
    p.add_argument("--tolerance", type=_positive, default=None,
                   help="kinetic energy per body (J) counted as settled (default: the "
                        "model's own, 1e-6 J unless it says otherwise)")
    p.add_argument("--max-steps", type=_at_least(1), default=200_000,
                   help="give up settling after this many steps (default 200000)")
    _model_options(p)
    p.add_argument("--out", metavar="STATE.xml", help="save the model here at the end")
    p.add_argument("--checkpoint-every", type=_at_least(1), metavar="K",
                   help="also save to --out every K steps")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_run)

    p = subcommand("sweep", help="run a model over a grid or sample of its parameters")
    p.add_argument("model", help="anything zora run accepts")
    p.add_argument("--vary", action="append", default=[], metavar="NAME=V1,V2|START:STOP:N",
                   help="a parameter and its values (repeatable)")
    p.add_argument("--samples", type=_at_least(1),
                   help="Latin-hypercube samples instead of the grid")
    p.add_argument("--seed", type=int, default=0, help="seed of the sampling and the models")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a fixed override for every run (repeatable)")
    p.add_argument("--habitat", metavar="PLAN", help="twister: a habitat file")
    p.add_argument("--scene", metavar="SCENE", help="quadmesher: a scene file")
    p.add_argument("--steps", type=_at_least(0), help="steps per run (default: until stable)")
    p.add_argument("--max-steps", type=_at_least(1), default=100_000,
                   help="give up settling after")
    p.add_argument("--time-limit", type=_positive, default=600.0, metavar="S",
                   help="seconds per run before it is recorded as timed out")
    p.add_argument("--max-runs", type=_at_least(1), default=MAX_RUNS, metavar="N",
                   help=f"refuse a sweep of more runs (default {MAX_RUNS:,})")
    p.add_argument("--workers", type=_at_least(1), help="local worker processes (default: cores)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="a dask.distributed cluster")
    p.add_argument("--out", metavar="DIR", help="the folder to write")
    p.add_argument("--resume", metavar="DIR", help="continue the sweep in DIR")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_sweep)

    p = subcommand("view", help="open a model in the browser GUI (live, editable)")
    p.add_argument("model", help="anything zora run accepts (name, file.py:function, .xml)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to bind (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=int, default=8080,
                   help="TCP port (default 8080; 0: any free port)")
    p.add_argument("--next-free-port", action="store_true",
                   help="if --port is busy, take the next free one (else: an error)")
    p.add_argument("--lighting", choices=("studio", "plain"), default="studio",
                   help="studio: environment map and shadows (for a graphics card); plain: "
                        "lights only, fast where the browser renders in software")
    p.add_argument("--paused", action="store_true", help="open paused")
    p.add_argument("--steps-per-frame", type=_at_least(1), default=1, metavar="N",
                   help="simulation steps between two chances for the GUI to act")
    _model_options(p)
    p.set_defaults(func=cmd_view)

    p = subcommand("validate", help="check a saved model file, a Twister habitat (.json "
                                    "with a slab, .dxf) or a QuadMesher scene (.json) as "
                                    "a run would read it; prints ok or the errors")
    p.add_argument("file")
    p.set_defaults(func=cmd_validate)

    p = subcommand("export", help="convert a saved model for CAD (formats or XSLT)")
    p.add_argument("file", nargs="?", help="a saved model (state.xml)")
    p.add_argument("--to", metavar="FORMAT", help="a format from --list")
    p.add_argument("--xsl", metavar="SHEET", help="an XSLT 1.0 stylesheet (name or path)")
    p.add_argument("-o", "--output", help="the file to write")
    p.add_argument("--opt", action="append", default=[], metavar="NAME=VALUE",
                   help="an option of the format (repeatable; see --list)")
    p.add_argument("--list", action="store_true", help="the formats and shipped stylesheets")
    p.set_defaults(func=cmd_export)

    p = subcommand("info", help="version, models and docs; or a model's components, "
                                    "properties (units, ranges, docs) and metrics")
    p.add_argument("model", nargs="?", help="a shipped model's name, path/to/file.py:function "
                                            "or a saved state.xml")
    _model_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=cmd_info)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``zora`` console script; returns the exit status (see the module
    docstring)."""
    from zora.core.errors import UserCodeError, ZoraError, raised_at

    parser = build_parser()
    args = parser.parse_args(argv)
    debug = getattr(args, "traceback", False) or bool(os.environ.get("ZORA_DEBUG"))
    prefix = _color("zora: error:", "31", sys.stderr)
    try:
        return args.func(args)
    except UserCodeError as exc:
        if debug:
            raise
        print(f"{prefix} {exc} (--traceback for the whole trace)", file=sys.stderr)
        return EXIT_CODE
    except BrokenPipeError:  # the reader of our output went away (| head): not an error
        # (before OSError, which it is a kind of)
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115
        return 0
    except (UsageError, ZoraError, ValueError, OSError) as exc:
        if debug:
            raise
        print(f"{prefix} {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("zora: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug: zora's or in code it runs
        if debug:
            raise
        print(f"{prefix} {raised_at(exc)}: {type(exc).__name__}: {exc} (an error in Python code "
              f"that ran: --traceback shows the whole trace; if it is zora's, please "
              f"report it)", file=sys.stderr)
        return EXIT_CODE


if __name__ == "__main__":
    sys.exit(main())
