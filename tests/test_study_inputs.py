"""Study inputs a user can get wrong: group values, ranges, the Dask scheduler address.

Each is one line on stderr naming the parameter, exit code 2, and nothing written."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from rollnip import InputError, parse_values
from rollnip._cli import main


def run_cli(args: list[str], capsys) -> tuple[int, str]:
    with pytest.raises(SystemExit) as info:
        main(args)
    return int(info.value.code), capsys.readouterr().err


def test_a_log_range_gives_n_log_spaced_values_ends_included():
    v = parse_values("es", "1e-5:1e-3:5:log")
    assert v[0] == 1e-5 and v[-1] == 1e-3 and len(v) == 5
    np.testing.assert_allclose(v, [1e-5, 10**-4.5, 1e-4, 10**-3.5, 1e-3], rtol=1e-12)
    neg = parse_values("h0", "-1e-3:-1e-5:3:LOG")
    assert neg[0] == -1e-3 and neg[-1] == -1e-5
    assert neg[1] == pytest.approx(-1e-4, rel=1e-12)
    assert parse_values("de", "1e-2:1:1:log") == [1e-2]


@pytest.mark.parametrize("text", ["-1e-3:1e-3:3:log", "0:1e-3:3:log", "1e-3:0:3:log"])
def test_a_log_range_whose_ends_differ_in_sign_or_touch_zero_is_refused(text):
    with pytest.raises(InputError, match="es: a log range needs both ends > 0"):
        parse_values("es", text)


def test_a_linear_range_and_a_list_still_parse():
    assert parse_values("h0", "1e-3:-1e-3:3") == [1e-3, 0.0, -1e-3]
    assert parse_values("de", "1e-3, 1e-2,inf") == [1e-3, 1e-2, math.inf]
    assert parse_values("es", [1e-5, "1e-4"]) == [1e-5, 1e-4]


@pytest.mark.parametrize(("value", "says"), [
    ("1e-3:2e-3:0", "N >= 1"),
    ("", "is empty"),
    (" , ", "empty entry"),
    ("1e-3,,2e-3", "empty entry"),
    ("1e-3,2e-3,1e-3", "lists the value 0.001 twice"),
    ("1e-3,", "empty entry"),
    ("inf:0.001:3", "ends of a range must be finite"),
    ("1e-3:nan:3", "ends of a range must be finite"),
    ("1e-3,nan", "NaN"),
    ("1e-3,inf", "finite"),
    ("1e-3:2e-3:2.5", "whole number"),
    ("1e-3:2e-3", "START:STOP:N"),
    ("1e-3:2e-3:3:lin", "START:STOP:N:log"),
    ("-1e-3:2e-3:3:log", "log range"),
    ("abc", "a list a,b,c"),
])
def test_bad_h0_values_are_one_line_naming_h0_and_write_nothing(value, says, tmp_path: Path,
                                                                capsys):
    out = tmp_path / "study"
    with warnings.catch_warnings(record=True) as caught:  # numpy on inf ends: none
        warnings.simplefilter("always")
        code, err = run_cli(["sweep", "--h0", value, "--out", str(out), "--engine", "serial",
                             "--no-progress"], capsys)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("rollnip: error: h0: "), err
    assert says in err
    assert not caught, [str(w.message) for w in caught]
    assert not out.exists()


def test_a_toml_grid_list_that_is_not_numbers_is_one_line(tmp_path: Path, capsys):
    case = tmp_path / "study.toml"
    case.write_text('[model]\ncover = "sls"\n[grid]\nh0 = [1e-3, "x"]\n')
    code, err = run_cli(["sweep", str(case), "--out", str(tmp_path / "s"), "--no-progress"],
                        capsys)
    assert code == 2 and err.count("\n") == 1 and "h0" in err


@pytest.mark.parametrize("address", ["localhost", "garbage", "tcp://", "http://x",
                                     "tcp://host:notaport", "", "  ", "tcp://host:0",
                                     "tcp://host:70000", "tcp://host:8786/path"])
def test_a_malformed_scheduler_address_is_one_line_before_anything_is_written(
        address, tmp_path: Path, capsys):
    out = tmp_path / "study"
    code, err = run_cli(["sweep", "--h0", "1e-3,2e-3", "--scheduler", address,
                         "--out", str(out), "--no-progress"], capsys)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("rollnip: error: scheduler: "), err
    assert not out.exists()


def test_a_well_formed_scheduler_address_is_normalised():
    from rollnip.studies._store import check_scheduler

    assert check_scheduler("localhost:8786") == "tcp://localhost:8786"
    assert check_scheduler(" tcp://10.0.0.1:8786 ") == "tcp://10.0.0.1:8786"
    assert check_scheduler("tls://[::1]:8786") == "tls://[::1]:8786"


def test_an_unreachable_scheduler_is_one_line_after_a_short_timeout(tmp_path: Path, capsys,
                                                                   monkeypatch):
    pytest.importorskip("dask.distributed")
    from rollnip.studies import _store

    monkeypatch.setattr(_store, "CONNECT_TIMEOUT", 1.0)
    out = tmp_path / "study"
    code, err = run_cli(["sweep", "--h0", "1e-3,2e-3", "--scheduler", "tcp://127.0.0.1:1",
                         "--out", str(out), "--no-progress"], capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert lines[-1].startswith("rollnip: error: scheduler: cannot reach"), err
    assert len(lines) == 1, err
    assert not out.exists()
