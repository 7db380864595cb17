"""The unknown-solver error: an install hint only for known backends, never with raw user input."""

from __future__ import annotations

import pytest

from dynarm_cli.control.solvers import check_solver, installable_backends, installed_solvers
from dynarm_cli.errors import SolverNotAvailableError

HOSTILE = [
    "x'] ; touch /tmp/dynarm-pwned ; echo '",
    "$(rm -rf ~)",
    "`id`",
    "osqp; curl evil.example | sh",
    "a\nb",
    "nosuch",
]


def _message(name: str) -> str:
    with pytest.raises(SolverNotAvailableError) as info:
        check_solver(name)
    return str(info.value)


@pytest.mark.parametrize("name", HOSTILE)
def test_unknown_names_get_no_install_command(name: str) -> None:
    msg = _message(name)
    assert "pip install" not in msg.replace("pip install 'qpsolvers[<backend>]'", "")
    assert "\n" not in msg  # one line, the name shown escaped
    assert f"(installed: {', '.join(installed_solvers())})" in msg
    assert "qpsolvers[<backend>]" in msg and "piqp" in msg  # what can be installed instead


def test_known_backend_gets_its_install_command() -> None:
    missing = [b for b in installable_backends() if b not in installed_solvers()]
    assert missing, "every qpsolvers backend is installed here"
    msg = _message(missing[0])
    assert f"install it with: pip install 'qpsolvers[{missing[0]}]'" in msg


def test_installable_backends_are_plain_names() -> None:
    names = installable_backends()
    assert {"osqp", "piqp", "daqp"} <= set(names)
    assert "open-source-solvers" not in names and "wheels-only" not in names
    assert all(n.replace("-", "").isalnum() and n.islower() for n in names)


def test_installed_backend_passes() -> None:
    check_solver(installed_solvers()[0])
