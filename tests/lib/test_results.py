"""mcsensors.results: the shared result base and the short repr."""

import json
from dataclasses import dataclass, field

import numpy as np
import pytest

from mcsensors import results, triaxial
from mcsensors.results import MAX_REPR, FitResult, ShortRepr


# Small stand-ins with the shapes of the classes that derive from the base (ThermalModel, TriaxialCalibration).
@dataclass
class Thermalish(FitResult):
    """Like ThermalModel: positional fields of its own, and ``residuals`` re-declared (default None)."""

    bias_coeffs: np.ndarray
    t_ref_c: float
    temp_min_c: float
    temp_max_c: float
    scale_coeffs: np.ndarray | None = None
    residuals: np.ndarray | None = field(default=None, kw_only=True)
    n_temperatures: int = 0


@dataclass
class Triaxialish(FitResult):
    model: str = "diagonal"
    target_norm: float = 1.0
    T: np.ndarray = field(default_factory=lambda: np.eye(3))
    singular_values: np.ndarray = field(default_factory=lambda: np.zeros(0))

    _saved = ("model", "target_norm", "T")
    _rms_unit = "m/s²"


@dataclass
class Ownrepr(FitResult):
    def __repr__(self):
        return "mine"


def _triaxial(n=600, seed=0):
    rng = np.random.default_rng(seed)
    names = ("s_x", "s_y", "s_z", "b_x", "b_y", "b_z")
    return Triaxialish(params=np.array([1.01, 0.99, 1.0, 0.2, -0.1, 0.3]), names=names,
                       std=np.array([1e-4, 2e-4, np.inf, 1e-3, 1e-3, 1e-3]),
                       covariance=np.diag([1e-8, 4e-8, np.nan, 1e-6, 1e-6, 1e-6]),
                       residuals=0.01 * rng.standard_normal(n), model="diagonal", target_norm=9.8,
                       singular_values=np.array([2.0, 1.0, 0.5]))


# -- construction ------------------------------------------------------------------------------
def test_subclass_keeps_its_positional_fields():
    m = Thermalish(np.zeros((2, 3)), 25.0, 10.0, 50.0, scale_coeffs=np.ones((1, 3)))
    assert (m.t_ref_c, m.temp_min_c, m.temp_max_c) == (25.0, 10.0, 50.0)
    assert m.residuals is None and m.converged and m.params.shape == (0,)
    with pytest.raises(TypeError):  # base fields stay keyword-only
        Thermalish(np.zeros((2, 3)), 25.0, 10.0, 50.0, None, None, 0, np.zeros(1))


def test_redeclared_base_field_keeps_its_place_and_new_default():
    m = Thermalish(np.zeros((1, 3)), 0.0, 0.0, 1.0)
    assert m.residuals is None and np.isnan(m.rms)
    m2 = Thermalish(np.zeros((1, 3)), 0.0, 0.0, 1.0, residuals=np.ones((4, 3)))
    assert m2.rms == pytest.approx(np.sqrt(3))


def test_redeclaring_a_base_field_positionally_fails_loudly():
    # The rule the module docstring states: re-declared base fields must stay kw_only.
    with pytest.raises(TypeError, match="non-default argument"):
        @dataclass
        class Bad(FitResult):
            a: float
            residuals: np.ndarray | None = None


@pytest.mark.parametrize("name", ["rms", "passed", "correlation", "condition"])
def test_a_field_named_like_a_derived_property_is_refused(name):
    with pytest.raises(TypeError, match=f"declares the field\\(s\\) \\['{name}'\\], which FitResult derives"):
        type("Clash", (FitResult,), {"__annotations__": {name: float}, name: 0.0})


def test_defaults_are_not_shared_between_instances():
    a, b = FitResult(), FitResult()
    a.checks["x"] = False
    assert b.checks == {} and a.params is not b.params


# -- derived properties ------------------------------------------------------------------------
def test_rms_over_rows_of_vector_residuals():
    r = np.array([[3.0, 4.0], [0.0, 0.0]])      # norms 5 and 0
    assert FitResult(residuals=r).rms == pytest.approx(np.sqrt(12.5))
    assert FitResult(residuals=np.array([1.0, -1.0, 1.0])).rms == pytest.approx(1.0)
    assert np.isnan(FitResult().rms)


def test_passed_needs_convergence_and_every_check():
    assert FitResult().passed
    assert not FitResult(converged=False).passed
    assert not FitResult(checks={"chi2": True, "coverage": False}).passed
    assert FitResult(checks={"chi2": np.True_}).passed


def test_correlation_and_condition():
    r = _triaxial()
    c = r.correlation
    assert c[0, 0] == pytest.approx(1.0) and np.isnan(c[2, 2])
    assert r.condition == pytest.approx(4.0)
    assert Triaxialish(singular_values=np.array([1.0, 0.0])).condition == np.inf
    with pytest.raises(AttributeError, match="singular_values"):
        FitResult().condition


def test_as_table_is_the_triaxial_table():
    r = _triaxial()
    assert r.as_table() == triaxial.parameter_table(r.names, r.params, r.std)
    assert r.as_table().count("\n") == len(r.names)


def test_moved_helpers_equal_the_triaxial_ones():
    rng = np.random.default_rng(3)
    J = rng.standard_normal((50, 4)) * [1e-3, 1.0, 1e4, 1.0]
    JtJ = J.T @ J
    sv, rank = results.normalised_singular_values(JtJ)
    assert sv[0] >= sv[-1] > 0 and rank == 4
    # triaxial uses the shared helpers, not copies of them
    assert triaxial.free_covariance is results.free_covariance
    assert triaxial.parameter_table is results.parameter_table


# -- saving ------------------------------------------------------------------------------------
def test_to_dict_is_json_and_round_trips():
    r = _triaxial()
    d = json.loads(json.dumps(r.to_dict()))
    assert d["type"] == "Triaxialish" and d["version"] == 1
    assert d["std"]["s_z"] is None and d["params"]["b_x"] == 0.2
    assert d["model"] == "diagonal" and d["target_norm"] == 9.8 and d["T"] == np.eye(3).tolist()
    assert d["rms"] == pytest.approx(r.rms) and d["converged"] is True and d["message"] == ""
    back = Triaxialish.from_dict(d)
    assert np.array_equal(back.params, r.params) and back.names == r.names
    assert np.array_equal(back.std, r.std) and back.target_norm == 9.8
    assert back.residuals.shape == (0,) and np.isnan(back.covariance).all()
    assert back.covariance.shape == (6, 6)


def test_from_dict_on_the_base_picks_the_saved_type():
    d = _triaxial().to_dict()
    assert type(FitResult.from_dict(d)) is Triaxialish


def test_from_dict_refuses_another_type_and_newer_versions():
    d = _triaxial().to_dict()
    with pytest.raises(ValueError, match="holds a 'Triaxialish', not a Thermalish: load it with"):
        Thermalish.from_dict(d)
    with pytest.raises(ValueError, match="newer mcsensors"):
        Triaxialish.from_dict({**d, "version": 99})
    with pytest.raises(ValueError, match="'params' entry"):
        FitResult.from_dict({"type": "FitResult"})


def test_not_converged_result_saves_its_message():
    r = FitResult(params=np.array([1.0]), names=("a",), std=np.array([0.1]), converged=False,
                  message="the iteration limit was reached: raise max_iter")
    back = FitResult.from_dict(r.to_dict())
    assert not back.converged and back.message == r.message and not back.passed


# -- repr --------------------------------------------------------------------------------------
def test_fit_repr_is_short_and_shows_the_first_parameters():
    r = _triaxial(n=100_000)
    text = repr(r)
    assert len(text) <= MAX_REPR
    assert text.startswith("Triaxialish(model='diagonal', 6 params, rms=")
    assert "m/s²" in text and "converged, passed" in text
    assert "s_x=1.01±0.0001" in text and "s_z=1" in text and "b_x" not in text
    assert ".as_table() for all" in text
    assert "NOT converged" in repr(Triaxialish(converged=False))


def test_repr_survives_dataclass_and_long_names():
    names = tuple("p" * 150 + str(i) for i in range(5))
    r = Triaxialish(params=np.ones(5), names=names, std=np.ones(5))
    assert len(repr(r)) <= MAX_REPR and repr(r).endswith("…)")
    assert repr(Ownrepr()) == "mine"


@dataclass
class Intervals(ShortRepr):
    window_samples: int
    g: float
    label: str
    mask: np.ndarray
    segments: list
    hidden: np.ndarray = field(default=None, repr=False)


class Log(ShortRepr):
    def __init__(self):
        self.path = "flight.ulg"
        self.t = np.zeros(10)
        self._cache = np.zeros(10 ** 6)


def test_short_repr_of_containers():
    s = Intervals(51, 9.8, "x", np.zeros(600_000, bool), [1, 2, 3], hidden=np.zeros(3))
    assert repr(s) == ("Intervals(window_samples=51, g=9.8, label='x', mask=<array (600000,)>, "
                       "segments=<list of 3>)")
    assert repr(Log()) == "Log(path='flight.ulg', t=<array (10,)>)"


def test_short_repr_cuts_many_fields():
    class Plain(ShortRepr):
        def __init__(self):
            for i in range(100):
                setattr(self, f"field_{i}", float(i))

    text = repr(Plain())
    assert len(text) <= MAX_REPR and text.endswith("…)") and "field_0=0" in text


def test_from_dict_finds_the_latest_definition_of_a_class():
    # A reloaded module (importlib.reload in a lecture) defines its classes again.
    first = dataclass(type("Reloaded", (FitResult,), {}))
    second = dataclass(type("Reloaded", (FitResult,), {}))
    d = first(params=np.ones(1), names=("a",), std=np.ones(1)).to_dict()
    assert type(FitResult.from_dict(d)) is second
