"""The ``zora`` command: list, run and describe models.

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
    from zora.apps.catalog import build_model, parse_overrides
    from zora.core.errors import SimulationDiverged

    if args.steps is None and not args.until_stable:
        args.steps = 1000
    name, model = build_model(args.model, parse_overrides(args.set), seed=args.seed)
    total = args.steps if args.steps is not None else args.max_steps
    show = sys.stderr.isatty() and not args.quiet
    progress, close = _progress(total, show)
    try:
        result = model.run(steps=args.steps, until_stable=args.until_stable,
                           tolerance=args.tolerance, max_steps=args.max_steps,
                           progress=progress)
    except SimulationDiverged as exc:
        close()
        print(f"zora run: {name}: {exc}", file=sys.stderr)
        return EXIT_FAILED
    close()
    summary = {
        "model": name,
        "steps_run": result.steps,
        "stable": result.stable if args.until_stable else None,
        "wall_time_s": result.wall_seconds,
        "steps_per_s": result.steps_per_second,
        **model.metrics(),
    }
    if args.json:
        print(json.dumps({k: _json_safe(v) for k, v in summary.items()}))
    else:
        if args.until_stable and not result.stable:
            print(f"zora run: {name}: not settled after {result.steps} steps "
                  f"(raise --max-steps or --tolerance)", file=sys.stderr)
        _print_summary(f"{name}: {'settled' if result.stable else 'ran'} "
                       f"{result.steps} steps", summary)
    return 0 if (result.stable or not args.until_stable) else EXIT_FAILED


def cmd_info(args: argparse.Namespace) -> int:
    import zora
    from zora.apps.catalog import CATALOG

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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="zora", description="Self-organising, agent-based simulations for design.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("list", help="the models that ship")
    p.set_defaults(func=cmd_list)

    p = sub.add_parser("run", help="run a model headless and print a summary")
    p.add_argument("model", help="a shipped model's name or path/to/file.py:function")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--steps", type=int, help="number of steps (default 1000)")
    mode.add_argument("--until-stable", action="store_true",
                      help="run until the kinetic energy per body stays below --tolerance")
    p.add_argument("--tolerance", type=float, default=1e-6,
                   help="kinetic energy per body (J) counted as settled (default 1e-6)")
    p.add_argument("--max-steps", type=int, default=200_000,
                   help="give up settling after this many steps (default 200000)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override a model parameter or a component property (repeatable)")
    p.add_argument("--seed", type=int, help="seed of the model's random generator")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("info", help="version, models and where the docs are")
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
    except (UsageError, ZoraError, ValueError, OSError) as exc:
        if os.environ.get("ZORA_DEBUG"):
            raise
        prefix = _color("zora: error:", "31", sys.stderr)
        print(f"{prefix} {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("zora: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
