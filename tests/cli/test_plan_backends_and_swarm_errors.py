"""The plan and swarm commands' solver surfaces.

``offboard plan --backend`` takes every registered backend; ``offboard
swarm`` turns solver trouble into exit 3, never a traceback.
"""

import json

import pytest

import offboard.swarm.runner as swarm_runner
from offboard.cli.common import EXIT_OK, EXIT_SOLVER
from offboard.cli.main import main
from offboard.planning import SolverFailed
from offboard.planning.backends import BACKENDS


@pytest.mark.parametrize("backend", sorted(BACKENDS))
def test_every_registered_backend_plans_table_4_2(backend, capsys):
    assert main(["plan", "table_4_2", "--backend", backend, "--json"]) == EXIT_OK
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "optimal"
    assert out["fuel"] == pytest.approx(39.42, rel=0.05)  # the QP is an inner set


def test_swarm_solver_trouble_is_exit_3_with_a_message(monkeypatch, capsys):
    def failing(*_args, **_kwargs):
        raise SolverFailed("clarabel", "NumericalError")

    monkeypatch.setattr(swarm_runner, "plan_swarm", failing)
    code = main(["swarm", "swap4", "--connect", "udpin:127.0.0.1:0"])
    err = capsys.readouterr().err
    assert code == EXIT_SOLVER
    assert "swarm plan failed" in err and "NumericalError" in err
    assert "Traceback" not in err
