"""The ``zora`` command: list, run, info, validate and export models.

Exit status: 0 success, 1 the simulation failed (diverged), 2 bad input (unknown model,
bad parameter, unreadable file). Errors are one line on stderr, never a traceback.
Results go to stdout (``--json``: one JSON object); progress and diagnostics to stderr.
Set ``ZORA_DEBUG=1`` to see the traceback behind an error message.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Callable, Sequence
from typing import Any

EXIT_FAILED = 1
EXIT_USAGE = 2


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
    if args.checkpoint_every is not None and (args.checkpoint_every < 1 or not args.out):
        raise UsageError("--checkpoint-every needs a positive number of steps and --out")
    name, model = _build(args)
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
    if args.json:
        print(json.dumps({k: _json_safe(v) for k, v in summary.items()}))
    else:
        if args.until_stable and not result.stable:
            print(f"zora run: {name}: not settled after {result.steps} steps "
                  f"(raise --max-steps or --tolerance)", file=sys.stderr)
        _print_summary(f"{name}: {'settled' if result.stable else 'ran'} "
                       f"{result.steps} steps", summary)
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
    sweep = Sweep(args.model, [parse_vary(v) for v in args.vary], Path(out), args.samples,
                  args.seed, fixed, args.steps, args.max_steps, args.time_limit)
    records = run_sweep(sweep, workers=args.workers, scheduler=args.scheduler,
                        resume=bool(args.resume), show_progress=not args.quiet and None)
    failed = [r for r in records.values() if r["status"] != "done"]
    print(f"{len(records)} runs: {len(records) - len(failed)} done, {len(failed)} failed; "
          f"{Path(out) / 'index.html'}")
    for rec in failed:
        print(f"  {rec['id']}: {rec['status']}: {rec['error']}", file=sys.stderr)
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    import importlib.util

    if importlib.util.find_spec("viser") is None:
        raise UsageError("the GUI needs the view extra: pip install 'zora-toolbox[view]'")
    if not 0 <= args.port <= 65535:
        raise UsageError(f"--port {args.port}: a TCP port is 0..65535")
    from zora.view import serve

    name, model = _build(args)
    return serve(model, host=args.host, port=args.port, paused=args.paused,
                 steps_per_frame=args.steps_per_frame, title=name)


def cmd_validate(args: argparse.Namespace) -> int:
    from zora.io import validate_file

    problems = validate_file(args.file)
    if not problems:
        print("ok")
        return 0
    for problem in problems:
        print(problem, file=sys.stderr)
    return EXIT_USAGE


def cmd_export(args: argparse.Namespace) -> int:
    from zora.io.exporters import export, formats
    from zora.io.xslt import resolve_stylesheet, shipped_stylesheets

    if args.list:
        from zora.io.exporters.registry import exporter_options

        print("formats (--to):")
        for name, desc in formats().items():
            print(f"  {name:<11} {desc}")
            for option in exporter_options(name):
                unit = f" {option.unit}" if option.unit else ""
                print(f"  {'':<11}   --opt {option.name}=... {option.doc} "
                      f"(default {option.default}{unit})")
        print("stylesheets (--xsl NAME or a path):")
        for name, path in shipped_stylesheets().items():
            print(f"  {name:<14} {path}")
        return 0
    if not args.file or not args.output or bool(args.to) == bool(args.xsl):
        raise UsageError("export needs FILE, -o OUTPUT and one of --to FORMAT or --xsl SHEET")
    if args.xsl:
        from zora.io import load
        from zora.io.atomic import write_atomic
        from zora.io.xslt import transform

        load(args.file)  # the input must be a valid model file, checked in full
        data = transform(args.file, resolve_stylesheet(args.xsl))
        write_atomic(args.output, lambda stream: stream.write(data))
    else:
        from zora.io import load

        model = load(args.file)
        options = {}
        for item in args.opt:
            key, sep, value = item.partition("=")
            if not sep or not key:
                raise UsageError(f"--opt {item}: expected NAME=VALUE")
            options[key.strip()] = value.strip()
        try:
            summary = export(model, args.to, args.output, options)
        except KeyError as exc:
            raise UsageError(exc.args[0]) from None
        if summary:
            print(summary)
    print(f"wrote {args.output}", file=sys.stderr)
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    import zora
    from zora.apps.catalog import CATALOG

    if args.file:
        from zora.io import load

        model = load(args.file)
        metrics = model.metrics()
        if args.json:
            print(json.dumps({"file": args.file, "model": model.name,
                              **{k: _json_safe(v) for k, v in metrics.items()}}))
        else:
            _print_summary(f"{args.file}: {model.name}", metrics)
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


def _model_options(p: argparse.ArgumentParser) -> None:
    """The options that shape the model ``run`` and ``view`` build (see ``_build``)."""
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override a model parameter or a component property (repeatable)")
    p.add_argument("--seed", type=int, help="seed of the model's random generator")
    p.add_argument("--habitat", metavar="PLAN", help="twister: a habitat file (.json or .dxf)")
    p.add_argument("--scene", metavar="SCENE", help="quadmesher: a scene file (.json)")


def _build(args: argparse.Namespace) -> tuple[str, Any]:
    """The model named by ``args.model`` with the ``_model_options`` applied."""
    from zora.apps.catalog import build_model, parse_overrides

    overrides = parse_overrides(args.set)
    for option in ("habitat", "scene"):
        if getattr(args, option):
            overrides[option] = getattr(args, option)
    name, model = build_model(args.model, overrides, seed=args.seed)
    for note in model.notes():
        print(f"zora {args.command}: note: {note}", file=sys.stderr)
    return name, model


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="zora", description="Self-organising, agent-based simulations for design.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("list", help="the models that ship")
    p.set_defaults(func=cmd_list)

    p = sub.add_parser("run", help="run a model headless and print a summary")
    p.add_argument("model", help="a shipped model's name, path/to/file.py:function, or a "
                                 "saved state.xml to continue")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--steps", type=int, help="number of steps (default 1000)")
    mode.add_argument("--until-stable", action="store_true",
                      help="run until the kinetic energy per body stays below --tolerance")
    p.add_argument("--tolerance", type=float, default=None,
                   help="kinetic energy per body (J) counted as settled (default: the "
                        "model's own, 1e-6 J unless it says otherwise)")
    p.add_argument("--max-steps", type=int, default=200_000,
                   help="give up settling after this many steps (default 200000)")
    _model_options(p)
    p.add_argument("--out", metavar="STATE.xml", help="save the model here at the end")
    p.add_argument("--checkpoint-every", type=int, metavar="K",
                   help="also save to --out every K steps")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("sweep", help="run a model over a grid or sample of its parameters")
    p.add_argument("model", help="anything zora run accepts")
    p.add_argument("--vary", action="append", default=[], metavar="NAME=V1,V2|START:STOP:N",
                   help="a parameter and its values (repeatable)")
    p.add_argument("--samples", type=int, help="Latin-hypercube samples instead of the grid")
    p.add_argument("--seed", type=int, default=0, help="seed of the sampling and the models")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a fixed override for every run (repeatable)")
    p.add_argument("--habitat", metavar="PLAN", help="twister: a habitat file")
    p.add_argument("--scene", metavar="SCENE", help="quadmesher: a scene file")
    p.add_argument("--steps", type=int, help="steps per run (default: until stable)")
    p.add_argument("--max-steps", type=int, default=100_000, help="give up settling after")
    p.add_argument("--time-limit", type=float, default=600.0, metavar="S",
                   help="seconds per run before it is recorded as timed out")
    p.add_argument("--workers", type=int, help="local worker processes (default: cores)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="a dask.distributed cluster")
    p.add_argument("--out", metavar="DIR", help="the folder to write")
    p.add_argument("--resume", metavar="DIR", help="continue the sweep in DIR")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("view", help="open a model in the browser GUI (live, editable)")
    p.add_argument("model", help="anything zora run accepts (name, file.py:function, .xml)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to bind (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=int, default=8080, help="TCP port (default 8080)")
    p.add_argument("--paused", action="store_true", help="open paused")
    p.add_argument("--steps-per-frame", type=int, default=1, metavar="N",
                   help="simulation steps between two chances for the GUI to act")
    _model_options(p)
    p.set_defaults(func=cmd_view)

    p = sub.add_parser("validate", help="check a saved model file; prints ok or the errors")
    p.add_argument("file")
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("export", help="convert a saved model for CAD (formats or XSLT)")
    p.add_argument("file", nargs="?", help="a saved model (state.xml)")
    p.add_argument("--to", metavar="FORMAT", help="a format from --list")
    p.add_argument("--xsl", metavar="SHEET", help="an XSLT 1.0 stylesheet (name or path)")
    p.add_argument("-o", "--output", help="the file to write")
    p.add_argument("--opt", action="append", default=[], metavar="NAME=VALUE",
                   help="an option of the format (repeatable; see --list)")
    p.add_argument("--list", action="store_true", help="the formats and shipped stylesheets")
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("info", help="version, models and docs; or a saved model's metrics")
    p.add_argument("file", nargs="?", help="a saved model (state.xml) to summarise")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=cmd_info)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``zora`` console script."""
    from zora.core.errors import ZoraError

    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "steps", None) is not None and args.steps < 0:
        parser.error("--steps must not be negative")
    try:
        return args.func(args)
    except (UsageError, ZoraError, ValueError, OSError, RuntimeError) as exc:
        if os.environ.get("ZORA_DEBUG"):
            raise
        prefix = _color("zora: error:", "31", sys.stderr)
        print(f"{prefix} {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("zora: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of our output went away (| head): not an error
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115
        return 0


if __name__ == "__main__":
    sys.exit(main())
