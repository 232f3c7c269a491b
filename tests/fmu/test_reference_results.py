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
    """The committed CSVs are what the generator writes today (python -m fmus.reference.results)."""
    for path, text in results.csv_texts(model).items():
        assert path.read_text() == text, f"{path} is not current: python -m fmus.reference.results"
