"""Messages (issue 25, item 5): argparse errors are one line; NNSTAB_WORKERS is validated in one line; a strict
bound is stated as one ("less than 2**32", not "at most 4294967296, got 4294967296")."""

from __future__ import annotations

import io
from contextlib import redirect_stderr, redirect_stdout

import pytest

from nnstab_sym import cli
from nnstab_sym.errors import UsageError
from tests.project.test_bad_input import CAMPAIGN


def _main(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with redirect_stderr(err), redirect_stdout(io.StringIO()):
        try:
            code = cli.main(argv)
        except SystemExit as exc:  # argparse exits
            code = exc.code
    return code, err.getvalue()


@pytest.mark.parametrize("argv", [[], ["simulate"], ["simulate", "x.toml", "--backend", "zz"], ["nope"],
                                  ["verify", "--seed", "abc"], ["study", "s.toml", "--workers"]])
def test_argparse_errors_are_one_line(argv):
    """The old code printed the usage (several lines) and then the message."""
    code, err = _main(argv)
    assert code == 2 and err.count("\n") == 1 and err.startswith("nnstab: error: ") and "--help" in err, err


@pytest.mark.parametrize("value", ["0", "-1", "abc", "1.5"])
def test_a_bad_nnstab_workers_is_one_line(monkeypatch, value):
    """The old code accepted them silently (any value but 1 meant "fork")."""
    monkeypatch.setenv("NNSTAB_WORKERS", value)
    code, err = _main(["cache"])
    assert code == 2 and err.count("\n") == 1 and "NNSTAB_WORKERS must be a positive integer" in err, err
    assert repr(value) in err


def test_a_good_nnstab_workers_is_accepted(monkeypatch):
    for value in ("1", "2", " 4 "):
        monkeypatch.setenv("NNSTAB_WORKERS", value)
        assert _main(["cache"])[0] == 0


def test_a_strict_bound_is_stated_as_one():
    from nnstab_sym.verification import campaign

    with pytest.raises(UsageError) as exc:
        campaign.parse({**CAMPAIGN, "seed": 2**32}, "c.toml")
    msg = str(exc.value)
    assert "seed must be less than 4294967296, got 4294967296" in msg and "at most" not in msg, msg
