"""The `harness` command: a thin argparse layer over library functions."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence


def _cmd_build(args: argparse.Namespace) -> int:
    from harness.build import build_all

    for path in build_all(only=set(args.only) if args.only else None):
        print(f"built {path}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from harness.demo import run_platform_demo

    return run_platform_demo()


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="harness", description="Stewart platform co-simulation harness")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("build", help="build every FMU (and scenario archive) into build/")
    p.add_argument("--only", nargs="*", help="model names to build")
    p.set_defaults(func=_cmd_build)
    p = sub.add_parser("demo", help="simulate the PlatformDynamics FMU alone under fmpy")
    p.set_defaults(func=_cmd_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
