"""The qpsolvers backend: inner polyhedral thrust set, true constraints hold."""

import math

import numpy as np
import pytest
from cvxpy_oracle import residuals
from hypothesis import given, settings
from hypothesis import strategies as st

import offboard
from offboard.planning.polyhedral import thrust_facets

QP = offboard.PlannerSettings(backend="qpsolvers")


@pytest.mark.parametrize("name", ["table_4_1", "table_4_2", "table_4_3"])
def test_qp_plans_satisfy_the_true_conic_constraints(name):
    """Every QP plan is feasible for the SOCP; its fuel is near the optimum."""
    m = offboard.load_mission(name)
    qp, socp = offboard.plan(m, QP), offboard.plan(m)
    res = residuals(m, qp.position, qp.velocity, qp.accel, qp.sigma)
    assert max(res.values()) <= 1e-6, res
    np.testing.assert_allclose(qp.sigma, np.linalg.norm(qp.accel, axis=1))
    assert qp.fuel >= socp.fuel * (1 - 1e-6)
    assert qp.fuel <= socp.fuel * 1.02
    assert qp.stats.backend == "qpsolvers:clarabel"


@pytest.mark.parametrize("solver", ["osqp", "highs"])
def test_other_qp_solvers_agree(solver):
    """The same QP through another installed solver gives the same fuel."""
    m = offboard.load_mission("table_4_2")
    ref = offboard.plan(m, QP)
    other = offboard.plan(
        m, offboard.PlannerSettings(backend="qpsolvers", qp_solver=solver)
    )
    assert other.fuel == pytest.approx(ref.fuel, rel=2e-3)


def test_unknown_qp_solver_is_a_clear_error():
    """A solver qpsolvers does not have is named in the error, with the choices."""
    with pytest.raises(ValueError, match="nosuchsolver.*expected an installed.*osqp"):
        offboard.PlannerSettings(backend="qpsolvers", qp_solver="nosuchsolver")


@settings(max_examples=300, deadline=None)
@given(
    st.tuples(st.floats(-20, 20), st.floats(-20, 20), st.floats(-1, 20)).map(np.array),
    st.integers(3, 16),
    st.integers(1, 6),
    st.floats(10, 80),
)
def test_polytope_lies_inside_the_cones(u, azimuth, elevation, tilt_deg):
    """Any u inside the facets is inside the pointing cone and the rho2 ball.

    A u outside is first moved along the line to an interior point (half
    thrust straight up) onto the polytope's boundary, the tightest case.
    """
    rho2, theta = 14.68, math.radians(tilt_deg)
    G, h = thrust_facets(rho2, theta, azimuth, elevation)
    centre = np.array([0.0, 0.0, rho2 / 2])
    slack = h - G @ centre
    assert np.all(slack > 0)  # the centre is inside
    if not np.all(G @ u <= h):
        along = G @ (u - centre)
        ahead = along > 0
        with np.errstate(over="ignore"):  # facets almost parallel to the line
            scale = np.min(slack[ahead] / along[ahead], initial=1.0)
        u = centre + float(scale) * (u - centre)
        assert np.all(G @ u <= h + 1e-9)  # on the boundary
    norm = float(np.linalg.norm(u))
    assert norm <= rho2 * (1 + 1e-12)
    assert u[2] >= norm * math.cos(theta) - 1e-9


def test_polytope_touches_the_ball_on_the_axis_and_the_cone_edge():
    """The inner polytope is tight: it reaches rho2 straight up and at the edge."""
    rho2, theta = 14.68, math.radians(45)
    G, h = thrust_facets(rho2, theta, 8, 4)
    up = np.array([0.0, 0.0, rho2])
    vertex = math.pi / 8  # azimuth of a vertex of the inscribed 8-gon
    edge = rho2 * np.array(
        [math.sin(theta) * math.cos(vertex), math.sin(theta) * math.sin(vertex),
         math.cos(theta)]
    )  # fmt: skip
    assert np.all(G @ up <= h + 1e-9)
    assert np.all(G @ edge <= h + 1e-9)
    assert not np.all(G @ (1.01 * up) <= h)
