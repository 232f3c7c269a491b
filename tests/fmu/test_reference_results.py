"""Every built FMU against its committed `<Model>_ref.csv` (an independent computation: see the
model's reference/result.py for the formulation and why its tolerance), and the CSVs are current."""

from __future__ import annotations

import numpy as np
import pytest

from buildtools.build import FMU_SOURCES, build_fmu
from fmus.common import vocabulary as vocab
from fmus.reference import results

MODELS = [m.name for m in vocab.MODELS]


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("reference_fmus")
    return {s.model_name: build_fmu(s, out) for s in FMU_SOURCES}


@pytest.mark.parametrize("model", MODELS)
def test_fmu_matches_its_reference_result(built, model):
    case = results.case(model)
    ref = results.read_csv(results.folder(model) / f"{model}_ref.csv")
    got = results.run_fmu(built[model], case)
    assert set(got) == set(ref) - {"time"}, "the reference has every output, nothing else"
    assert set(case.tolerance) == set(got), "every output has a stated tolerance"
    np.testing.assert_array_equal(ref["time"], case.time)
    for name, values in got.items():
        err = float(np.max(np.abs(values - ref[name])))
        assert err <= case.tolerance[name], f"{model}.{name}: {err:.3g} > {case.tolerance[name]:.3g}"


@pytest.mark.parametrize("model", MODELS)
def test_reference_moves_more_than_its_tolerance(model):
    """A reference that stays inside its tolerance band would pass any FMU: each has outputs that
    move by far more than their tolerance."""
    ref = results.read_csv(results.folder(model) / f"{model}_ref.csv")
    tol = results.case(model).tolerance
    moving = [n for n in tol if np.ptp(ref[n]) > 100 * max(tol[n], 1e-300)]
    assert len(moving) >= len(tol) // 2


@pytest.mark.slow
@pytest.mark.parametrize("model", MODELS)
def test_committed_csvs_are_current(model):
    """The committed CSVs are what the generator computes today (python -m fmus.reference.results),
    within round-off: a fraction of each output's stated tolerance (not byte for byte: the last bits
    of BLAS, LAPACK and numpy's SIMD loops depend on the CPU)."""
    for path, text in results.csv_texts(model).items():
        stale = results.stale_columns(model, path, text)
        assert not stale, f"{path} is not current ({stale[:3]}): python -m fmus.reference.results"


@pytest.mark.parametrize("model", MODELS)
def test_a_changed_reference_is_not_current(model, tmp_path):
    """The round-off allowance does not hide a changed reference: an output moved by its stated
    tolerance, a dropped row, a renamed column or a time moved by one ulp is stale."""
    (path, text), *_ = results.csv_texts(model).items()  # the <Model>_ref.csv
    assert path.name == f"{model}_ref.csv"
    fresh = results.read_csv(path)
    tol = results.case(model).tolerance
    name = max(tol, key=lambda n: np.ptp(fresh[n]))
    moved = dict(fresh, **{name: fresh[name] + max(tol[name], 1e-300)})
    assert results.stale_columns(model, path, _text(moved)) != []
    assert results.stale_columns(model, path, _text({k: v[:-1] for k, v in fresh.items()})) != []
    renamed = {("x" + k if k == name else k): v for k, v in fresh.items()}
    assert results.stale_columns(model, path, _text(renamed)) != []
    shifted = dict(fresh, time=np.nextafter(fresh["time"], np.inf))
    assert results.stale_columns(model, path, _text(shifted)) != []
    assert results.stale_columns(model, tmp_path / "none.csv", text) != []


def _text(columns: dict[str, np.ndarray]) -> str:
    names = list(columns)
    rows = zip(*(columns[n] for n in names), strict=True)
    return ",".join(names) + "\n" + "".join(",".join(repr(float(v)) for v in r) + "\n" for r in rows)
