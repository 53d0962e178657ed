"""The float32 observation does not change the digits docs/REPRODUCTION.md reports
(studies/float64_check/run.py: the same episode with a float64 loop)."""

from __future__ import annotations

import importlib.util

import pytest

from agents.paths import PROJECT_ROOT as ROOT


def _check_module():
    spec = importlib.util.spec_from_file_location("float64_check",
                                                  ROOT / "studies" / "float64_check" / "run.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("config", ["paper.yaml", "tuned.yaml"])
def test_float64_loop_gives_the_reported_digits(config: str) -> None:
    rows = _check_module().compare(str(ROOT / "configs" / config))
    assert {k for k, *_ in rows} >= {"u_mean", "u_var", "max_abs_error_after_T", "rmse"}
    assert all(same for *_, same in rows), [r for r in rows if not r[-1]]
