"""mcsensors.optimize: the lecture's LM, checked against scipy's MINPACK."""

import numpy as np
import pytest
from scipy.optimize import least_squares

from mcsensors import accelerometer as acc
from mcsensors import triaxial
from mcsensors.optimize import levenberg_marquardt


@pytest.mark.parametrize("seed", range(5))
def test_matches_minpack_on_exponential_fits(seed):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 2, 50)
    a, k, c = rng.uniform(0.5, 3), rng.uniform(0.5, 3), rng.uniform(-1, 1)
    y = a * np.exp(-k * t) + c + 0.01 * rng.standard_normal(t.size)
    fun = lambda p: p[0] * np.exp(-p[1] * t) + p[2] - y  # noqa: E731
    jac = lambda p: np.c_[np.exp(-p[1] * t), -p[0] * t * np.exp(-p[1] * t), np.ones_like(t)]  # noqa: E731
    ours = levenberg_marquardt(fun, jac, [1.0, 1.0, 0.0])
    ref = least_squares(fun, [1.0, 1.0, 0.0], jac=jac, method="lm", xtol=1e-14, ftol=1e-14)
    assert ours.converged
    np.testing.assert_allclose(ours.x, ref.x, rtol=1e-7, atol=1e-9)
    assert ours.cost == pytest.approx(2 * ref.cost, rel=1e-10)  # scipy's cost is ½ Σ r²


def test_rosenbrock_from_far_away():
    fun = lambda p: np.array([10 * (p[1] - p[0] ** 2), 1 - p[0]])  # noqa: E731
    jac = lambda p: np.array([[-20 * p[0], 10.0], [-1.0, 0.0]])  # noqa: E731
    res = levenberg_marquardt(fun, jac, [-1.2, 1.0])
    np.testing.assert_allclose(res.x, [1.0, 1.0], atol=1e-8)


@pytest.mark.parametrize("model", ["diagonal", "triangular"])
def test_calibration_same_with_both_solvers(model):
    rng = np.random.default_rng(7)
    truth = [1.01, 0.99, 1.0, 0.2, -0.1, 0.3] if model == "diagonal" else [0.01, -0.02, 0.005, 1.01, 0.99, 1.0, 0.2, -0.1, 0.3]
    raw = acc.simulate_static_poses(truth, model=model, n_poses=20, samples_per_pose=30, rng=rng)
    a = triaxial.fit_norm(raw, acc.G, model=model, solver="lm")
    b = triaxial.fit_norm(raw, acc.G, model=model, solver="minpack")
    np.testing.assert_allclose(a.params, b.params, rtol=1e-8, atol=1e-10)
    with pytest.raises(ValueError, match="unknown solver"):
        triaxial.fit_norm(raw, acc.G, solver="newton")


# -- optimize.solve, the one entry point (issue 20) ---------------------------------
import warnings  # noqa: E402

from mcsensors.optimize import ConvergenceWarning, LMResult, solve  # noqa: E402


def _exp_problem(seed=0):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 2, 50)
    y = 1.7 * np.exp(-2.2 * t) + 0.3 + 0.01 * rng.standard_normal(t.size)
    y[::10] += 0.5  # outliers, for the robust-loss case
    fun = lambda p: p[0] * np.exp(-p[1] * t) + p[2] - y  # noqa: E731
    jac = lambda p: np.c_[np.exp(-p[1] * t), -p[0] * t * np.exp(-p[1] * t), np.ones_like(t)]  # noqa: E731
    return fun, jac, np.array([1.0, 1.0, 0.0])


# Each caller's options: solve must give their x bit for bit.
LM_OPTIONS = [{}, {"lam0": 1e-2}, {"lam0": 1e-3}, {"max_iter": 7}]
MINPACK_OPTIONS = [
    {"x_scale": "jac", "xtol": 1e-12, "ftol": 1e-12, "gtol": 1e-12, "max_nfev": 600},
    {"x_scale": "jac", "xtol": 1e-12, "ftol": 1e-12, "gtol": 1e-12},
    {"x_scale": "jac", "max_nfev": 40},
]


@pytest.mark.parametrize("options", LM_OPTIONS)
def test_solve_lm_is_levenberg_marquardt(options):
    fun, jac, x0 = _exp_problem()
    ref = levenberg_marquardt(fun, jac, x0, **options)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        res = solve(fun, jac, x0, lm=options)
    assert np.array_equal(res.x, ref.x) and np.array_equal(res.fun, ref.fun) and np.array_equal(res.jac, ref.jac)
    assert (res.cost, res.nfev, res.njev, res.converged) == (ref.cost, ref.nfev, ref.njev, ref.converged)
    assert res.solver == "lm" and res.message


@pytest.mark.parametrize("options", MINPACK_OPTIONS)
def test_solve_minpack_is_least_squares(options):
    fun, jac, x0 = _exp_problem()
    ref = least_squares(fun, x0, jac=jac, method="lm", **options)
    res = solve(fun, jac, x0, solver="minpack", minpack=options)
    assert np.array_equal(res.x, ref.x) and np.array_equal(res.jac, ref.jac)
    assert res.nfev == ref.nfev and res.converged == ref.success and res.message == ref.message
    assert res.cost == float(ref.fun @ ref.fun) and res.solver == "minpack"


def test_solve_minpack_without_jacobian_and_with_robust_loss():
    # ultrasonic.fit_range today: scipy's default trf, a robust loss, a numerical Jacobian.
    fun, _, x0 = _exp_problem()
    options = dict(method="trf", loss="soft_l1", f_scale=0.05)
    ref = least_squares(fun, x0, **options)
    res = solve(fun, None, x0, solver="minpack", minpack=options)
    assert np.array_equal(res.x, ref.x) and res.converged and res.njev == (ref.njev or 0)
    assert np.array_equal(solve(fun, None, x0, solver="minpack").x, least_squares(fun, x0, method="lm").x)


def test_solve_warns_when_not_converged():
    fun, jac, x0 = _exp_problem()
    with pytest.warns(ConvergenceWarning, match=r"the thermal fit: lm stopped after \d+ evaluations without "
                      r"converging \(the iteration limit max_iter=1 was reached\); raise the iteration limit"):
        res = solve(fun, jac, x0, what="the thermal fit", lm={"max_iter": 1})
    assert not res.converged
    with pytest.warns(ConvergenceWarning, match="minpack stopped after"):
        assert not solve(fun, jac, x0, solver="minpack", minpack={"max_nfev": 1}).converged
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert not solve(fun, jac, x0, lm={"max_iter": 1}, warn=False).converged
        assert solve(fun, jac, x0).converged  # no warning when it converges


def test_convergence_warning_is_caught_by_both_old_filters():
    assert issubclass(ConvergenceWarning, UserWarning) and issubclass(ConvergenceWarning, RuntimeWarning)
    fun, jac, x0 = _exp_problem()
    with pytest.warns(RuntimeWarning):
        solve(fun, jac, x0, lm={"max_iter": 1})


def test_solve_refuses_unknown_solver_and_lm_without_jacobian():
    fun, jac, x0 = _exp_problem()
    with pytest.raises(ValueError, match=r"^unknown solver 'newton': use 'lm' \(mcsensors.optimize\) "
                       r"or 'minpack' \(scipy\)$"):
        solve(fun, jac, x0, solver="newton")
    with pytest.raises(ValueError, match="solver 'lm' needs the Jacobian"):
        solve(fun, None, x0)


def test_lmresult_old_construction_still_works():
    r = LMResult(np.zeros(1), np.zeros(2), np.zeros((2, 1)), 0.0, 1, 1, True)
    assert (r.message, r.solver) == ("", "lm")
    assert levenberg_marquardt(*_exp_problem()).message == ""  # levenberg_marquardt itself unchanged
