"""A trim written to its file (solved values to 8 digits, inputs as given) and read back is solved again from the
written digits: the orbit it was written from comes back to the solve's accuracy, and its Floquet multipliers with it;
an orbit that does not solve its trim is refused."""

import json

import numpy as np
import pytest

from ornithopter_ocp import floquet
from ornithopter_ocp.analysis.trim_polish import MAX_CHANGE, TrimPolishError, polish_trim
from ornithopter_ocp.analysis.trim_result import TrimResult
from ornithopter_ocp.study.io import stable_json


def _written(trim) -> dict:
    """The trim as a trim file holds it."""
    return json.loads(stable_json(trim.to_json(), trim_file=True)[0])


def test_the_written_digits_lose_the_orbits_accuracy_and_the_polish_restores_it(model, paper_trim):
    read = TrimResult.from_json(_written(paper_trim), model)
    scale = model.description.scales("states")[:, None]
    lost = np.max(np.abs(read.X - paper_trim.X) / scale)
    assert 1e-10 < lost < 1e-6  # 8 significant digits
    back = polish_trim(read, model)
    assert np.max(np.abs(back.X - paper_trim.X) / scale) < 1e-10
    assert np.allclose(back.orbit.p, paper_trim.orbit.p, rtol=1e-10, atol=1e-14)
    assert back.period_s == pytest.approx(paper_trim.period_s, rel=1e-13)
    for k, v in paper_trim.means.items():
        assert back.means[k] == pytest.approx(v, rel=1e-9, abs=1e-11)  # a level climb rate: 1e-12
    assert back.record.checks == read.record.checks and back.success  # the file's verification stands


def test_floquet_of_the_polished_trim_is_that_of_the_trim_written(model, paper_trim):
    back = polish_trim(TrimResult.from_json(_written(paper_trim), model), model)
    a, b = floquet(model, paper_trim, verify=False), floquet(model, back, verify=False)
    assert np.allclose(np.sort_complex(a.multipliers), np.sort_complex(b.multipliers), rtol=1e-8, atol=1e-10)


def test_an_orbit_that_does_not_solve_its_trim_is_refused(model, paper_trim):
    d = _written(paper_trim)
    X = np.array(d["orbit_record"]["orbit"]["X"])
    X[3] *= 1.5  # the forward speed half as large again along the whole orbit
    d["orbit_record"]["orbit"]["X"] = X.tolist()
    d["orbit_record"]["x0"] = X[:, 0].tolist()
    with pytest.raises(TrimPolishError, match="trim equations"):
        polish_trim(TrimResult.from_json(d, model), model)
    assert MAX_CHANGE < 1e-3
