"""Every CLI read is bounded: size cap, UTF-8, nesting and number-length limits."""

import json

import pytest

from mav_replan_ros.cli.main import main
from mav_replan_ros.core.errors import InputError
from mav_replan_ros.core.planning.inputs import JSON_MAX_DEPTH, STATE_FILE_MAX_BYTES, read_json_bounded


def _solve_file(capsys, path):
    rc = main(["solve", "--state-file", str(path)])
    _, err = capsys.readouterr()
    return rc, err


def test_dev_zero_is_refused_after_a_bounded_read(capsys):
    rc, err = _solve_file(capsys, "/dev/zero")
    assert rc == 2 and "larger than" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "raw, message",
    [
        (b"\xff\xfe{}", "not UTF-8"),
        (b"[" * 30_000 + b"]" * 30_000, "nests deeper"),
        (b'{"t_s": 1' + b"0" * 5000 + b"}", "number of 5001 characters"),
        (b'{"t_s": Infinity}', "non-finite value Infinity"),
        (b" " * (STATE_FILE_MAX_BYTES + 1), "larger than"),
    ],
)
def test_hostile_state_files_are_one_line_errors(capsys, tmp_path, raw, message):
    f = tmp_path / "s.json"
    f.write_bytes(raw)
    rc, err = _solve_file(capsys, f)
    assert rc == 2, err
    assert message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_a_directory_is_a_one_line_error(capsys, tmp_path):
    rc, err = _solve_file(capsys, tmp_path)
    assert rc == 2 and "is a directory" in err


def test_limits_admit_an_ordinary_state(tmp_path):
    d = {"t_s": 36.78, "r_m": [3.39e6, 1.2345678901234567e4, -5.0e-310], "v_mps": [1, 2, 3], "m_kg": 300, "eta": 0.2412}
    f = tmp_path / "s.json"
    f.write_text(json.dumps(d))
    assert read_json_bounded(f, "state file") == d
    nested = tmp_path / "n.json"
    nested.write_text("[" * JSON_MAX_DEPTH + "]" * JSON_MAX_DEPTH)
    read_json_bounded(nested, "state file")
    nested.write_text("[" * (JSON_MAX_DEPTH + 1) + "]" * (JSON_MAX_DEPTH + 1))
    with pytest.raises(InputError):
        read_json_bounded(nested, "state file")
