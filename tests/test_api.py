"""The public API (``mdo.api``): results, their one serialisation, one BLAS thread."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import numpy as np
import pytest
from threadpoolctl import threadpool_info

import mdo
from mdo import api
from mdo.cli import main
from mdo.problem import ProblemError

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
COARSE = {"ritz.terms": 20, "ritz.basis": "legendre"}


def _cli_json(*argv: str) -> dict:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main([*argv, "--json", "--no-plots"]) == 0
    return json.loads(out.getvalue())


def test_public_names_resolve_to_the_api() -> None:
    assert sorted(mdo.__all__) == sorted(
        ["analyse_flutter", "analyse_modes", "load", "run_optimization", "run_tradeoff"]
    )
    for name in mdo.__all__:
        assert getattr(mdo, name) is getattr(api, name)
    with pytest.raises(AttributeError):
        _ = mdo.no_such_name


def test_modes_result_is_the_cli_record() -> None:
    """``to_dict`` of the API result is what ``mdo modes --json`` prints (same keys,
    same values), and the elastic frequencies are the full list without the rigid zeros."""
    problem = mdo.load(PROBLEMS / "or1.toml", COARSE)
    res = mdo.analyse_modes(problem)
    record = json.loads(json.dumps(res.to_dict()))
    cli = _cli_json("modes", str(PROBLEMS / "or1.toml"), "--terms", "20", "--basis", "legendre")
    assert {k: cli[k] for k in record} == record
    assert res.modes.rigid == 2
    np.testing.assert_array_equal(res.elastic_frequencies_hz, res.frequencies_hz[2:])
    assert res.frequencies_hz[:2].tolist() == [0.0, 0.0]
    assert res.elastic_frequencies_hz[0] > 1.0


def test_flutter_result_is_the_cli_record() -> None:
    problem = mdo.load(PROBLEMS / "or1.toml", COARSE)
    res = mdo.analyse_flutter(problem)
    record = json.loads(json.dumps(res.to_dict()))
    cli = _cli_json("flutter", str(PROBLEMS / "or1.toml"), "--terms", "20", "--basis", "legendre")
    assert {k: cli[k] for k in record} == record
    assert record["q_flutter"] == res.q_flutter > 0.0
    assert record["mechanism"] == res.mechanism != "none"
    onsets = [c for c in record["crossings"] if c["kind"] == "onset"]
    assert onsets[0]["q"] == res.q_flutter


def test_flutter_needs_a_flight_section(tmp_path: Path) -> None:
    text = (PROBLEMS / "or1.toml").read_text(encoding="utf-8")
    head, _, rest = text.partition("\n[flight]")
    tail = rest[rest.index("\n[") :] if "\n[" in rest else ""
    path = tmp_path / "no_flight.toml"
    path.write_text(head + tail, encoding="utf-8")
    assert mdo.load(path).flight is None
    with pytest.raises(ProblemError, match="flight"):
        mdo.analyse_flutter(path)


def test_analyses_run_on_one_blas_thread_and_restore_the_callers(monkeypatch) -> None:
    """Inside an entry point every BLAS library has one thread; afterwards the
    caller's counts are back."""
    seen = []
    real = api.refined_modes

    def spy(aircraft):
        seen.append({lib["filepath"]: lib["num_threads"] for lib in threadpool_info()})
        return real(aircraft)

    monkeypatch.setattr(api, "refined_modes", spy)
    before = {lib["filepath"]: lib["num_threads"] for lib in threadpool_info()}
    mdo.analyse_modes(mdo.load(PROBLEMS / "or1.toml", COARSE))
    after = {lib["filepath"]: lib["num_threads"] for lib in threadpool_info()}
    assert set(seen[0].values()) == {1}
    assert after == before


def test_tradeoff_needs_exactly_one_kind_of_value(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="exactly one"):
        mdo.run_tradeoff(PROBLEMS / "or1_tailoring.toml", tmp_path)
    with pytest.raises(ValueError, match="exactly one"):
        mdo.run_tradeoff(
            PROBLEMS / "or1_tailoring.toml", tmp_path, budgets=[900.0], q_required=[8.0]
        )
