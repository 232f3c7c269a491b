"""The one plot script of every FMU: the built FMU run through fmpy on its fixed input sequence,
every output against `<Model>_ref.csv`, one panel per unit.

    .venv/bin/python -m fmus.reference.plot Setpoint [--fmu build/fmus/Setpoint.fmu]   # or: all

writes fmus/<folder>/<Model>.png (the figure of the FMU's README).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from fmus.common import vocabulary as vocab
from fmus.reference.results import case, folder, read_csv, run_fmu

BUILD = Path(__file__).resolve().parents[2] / "build" / "fmus"


def plot(model: str, fmu: Path | None = None, out: Path | None = None) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from fmpy import read_model_description

    fmu = fmu or BUILD / f"{model}.fmu"
    out = out or folder(model) / f"{model}.png"
    ref = read_csv(folder(model) / f"{model}_ref.csv")
    got = run_fmu(fmu, case(model))
    units = {v.name: v.unit or "1" for v in read_model_description(str(fmu)).modelVariables}
    by_unit: dict[str, list[str]] = {}
    for name in got:
        by_unit.setdefault(units[name], []).append(name)
    fig, axes = plt.subplots(len(by_unit), 1, figsize=(8, 2.2 * len(by_unit)), sharex=True, squeeze=False)
    for ax, (unit, names) in zip(axes[:, 0], by_unit.items(), strict=True):
        for name in names:
            (line,) = ax.plot(ref["time"], got[name], lw=1.2, label=name)
            ax.plot(ref["time"], ref[name], "--", color=line.get_color(), lw=0.8)
        ax.set_ylabel(unit)
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=6, ncol=min(6, len(names)), loc="best")
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle(f"{model}: FMU (solid) and {model}_ref.csv (dashed), every output", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="plot an FMU's outputs against its reference result")
    parser.add_argument("model", help="model name, or 'all'")
    parser.add_argument("--fmu", type=Path, help="the built FMU (default build/fmus/<Model>.fmu)")
    args = parser.parse_args(argv)
    models = [m.name for m in vocab.MODELS] if args.model == "all" else [args.model]
    for model in models:
        print(plot(model, args.fmu if len(models) == 1 else None))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
