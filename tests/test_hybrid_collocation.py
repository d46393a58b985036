"""Collocation of Section 5.3.2: both NLP solvers against a closed-form optimum, and a
problem with no solution reported as failed (not as a success at the initial guess)."""

import math

import numpy as np
import pytest

from vision_hover.hybrid.collocation import OcpProblem, solve_ocp
from vision_hover.hybrid.elementwise import columns

D, A = 1.0, 2.0  # rest-to-rest distance [m], |u| <= A [m/s^2]


def _double_integrator(terminal_speed: float = 0.0) -> OcpProblem:
    """Minimum time, rest to rest over D with |u| <= A: bang-bang, t_f = 2 sqrt(D / A)."""

    def f(X, U):
        return columns([X[:, 1], U[:, 0]])

    def terminal(X, U):
        x, v = X[:, 0], X[:, 1]
        return columns([x - D, D - x, terminal_speed - v, v - terminal_speed])

    return OcpProblem(f, np.zeros(2), np.array([-A]), np.array([A]), None, terminal, (0.1, 5.0),
                      np.array([[0.0, 0.0], [D, 0.0]]), np.array([[0.0], [0.0]]), 1.0, w_u=0.0)


@pytest.mark.parametrize("solver", ["ipopt", "slsqp"])
def test_minimum_time_double_integrator_matches_bang_bang(solver):
    sol = solve_ocp(_double_integrator(), n_nodes=20, solver=solver)
    assert sol.success and sol.status == "Solve_Succeeded"
    assert sol.max_defect < 1e-6 and sol.min_terminal > -1e-6
    # Hermite-Simpson with piecewise-linear u cannot switch inside an interval: within 5 %
    assert sol.t[-1] == pytest.approx(2.0 * math.sqrt(D / A), rel=0.05)
    assert np.all(np.abs(sol.u) <= A + 1e-9)


@pytest.mark.parametrize("solver", ["ipopt", "slsqp"])
def test_a_problem_without_solution_is_a_failure(solver):
    """Arriving at 10 m/s after 1 m needs t_f < 0.1 s or |u| = 50 m/s^2 > A: infeasible."""
    sol = solve_ocp(_double_integrator(terminal_speed=10.0), n_nodes=12, solver=solver)
    assert not sol.success
    assert sol.status != "Solve_Succeeded"


def test_unknown_solver_is_refused():
    with pytest.raises(ValueError, match="ipopt"):
        solve_ocp(_double_integrator(), solver="dido")
