from __future__ import annotations

import math

import numpy as np
import pytest

from codesign.spaces import Constraint, DesignSpace, Parameter, TaskSpace


@pytest.fixture
def space() -> DesignSpace:
    return DesignSpace(
        [
            Parameter("l", 0.05, 0.12, unit="m"),
            Parameter("alpha", -1.0, 1.0, unit="rad"),
        ],
        constraints=[
            Constraint(
                "tip_positive", lambda d: d[0] + 0.1 * d[1], "l + 0.1 alpha >= 0"
            )
        ],
    )


def test_description(space: DesignSpace) -> None:
    assert space.dim == 2
    assert space.names == ("l", "alpha")
    np.testing.assert_array_equal(space.bounds, [[0.05, -1.0], [0.12, 1.0]])
    assert space.to_dict()["constraints"] == ["tip_positive"]


def test_validate_accepts_sequence_and_mapping(space: DesignSpace) -> None:
    np.testing.assert_array_equal(space.validate([0.1, 0.5]), [0.1, 0.5])
    np.testing.assert_array_equal(space.validate({"alpha": 0.5, "l": 0.1}), [0.1, 0.5])
    assert space.as_dict([0.1, 0.5]) == {"l": 0.1, "alpha": 0.5}


@pytest.mark.parametrize(
    ("design", "fragments"),
    [
        ([0.2, 0.0], ["'l'", "0.2", "[0.05, 0.12] m"]),
        ([0.1, -3.0], ["'alpha'", "-3", "[-1, 1] rad"]),
        ([math.nan, 0.0], ["'l'", "not finite", "[0.05, 0.12] m"]),
        ([0.1, math.inf], ["'alpha'", "not finite"]),
        ([0.1], ["2 values", "shape (1,)"]),
        ([0.1, 0.2, 0.3], ["2 values"]),
        ({"l": 0.1}, ["missing ['alpha']"]),
        ({"l": 0.1, "alpha": 0.0, "beta": 1.0}, ["unknown ['beta']"]),
        (["a", "b"], ["numeric"]),
    ],
)
def test_validate_rejects(
    space: DesignSpace, design: object, fragments: list[str]
) -> None:
    with pytest.raises(ValueError) as err:
        space.validate(design)  # type: ignore[arg-type]
    for fragment in fragments:
        assert fragment in str(err.value)


def test_a_one_parameter_space_counts_its_value_in_the_singular() -> None:
    one = DesignSpace([Parameter("alpha3", 0.2, 2.9, unit="rad")])
    with pytest.raises(ValueError, match=r"must have 1 value \['alpha3'\], got shape"):
        one.validate([0.5, 0.6])


def test_constraint_violation_names_constraint_and_bounds() -> None:
    space = DesignSpace(
        [Parameter("a", 0.0, 1.0), Parameter("b", 0.0, 1.0)],
        [Constraint("a_below_b", lambda d: d[1] - d[0], "a must not exceed b")],
    )
    with pytest.raises(ValueError, match=r"a_below_b.*a must not exceed b.*a∈\[0, 1\]"):
        space.validate([0.9, 0.1])
    assert space.contains([0.1, 0.9])
    assert not space.contains([0.9, 0.1])


def test_unit_scaling_round_trip(space: DesignSpace) -> None:
    d = np.array([[0.05, -1.0], [0.12, 1.0], [0.085, 0.0]])
    u = space.to_unit(d)
    np.testing.assert_allclose(u, [[0, 0], [1, 1], [0.5, 0.5]])
    np.testing.assert_allclose(space.from_unit(u), d)


def test_sampling_is_seeded_in_bounds_and_valid() -> None:
    space = DesignSpace(
        [Parameter("a", 0.0, 1.0), Parameter("b", 0.0, 1.0)],
        [Constraint("a_below_b", lambda d: d[1] - d[0])],
    )
    x = space.sample(np.random.default_rng(3), 500)
    y = space.sample(np.random.default_rng(3), 500)
    np.testing.assert_array_equal(x, y)
    assert x.shape == (500, 2)
    assert (x >= 0).all() and (x <= 1).all()
    assert (x[:, 1] >= x[:, 0]).all()
    assert space.sample(np.random.default_rng(0)).shape == (2,)
    assert not np.array_equal(x, space.sample(np.random.default_rng(4), 500))


def test_unsatisfiable_constraint_raises() -> None:
    space = DesignSpace(
        [Parameter("a", 0.0, 1.0)], [Constraint("never", lambda d: -1.0)]
    )
    with pytest.raises(RuntimeError, match="never"):
        space.sample(np.random.default_rng(0), max_tries=10)


def test_bad_parameter_declarations() -> None:
    with pytest.raises(ValueError, match="below"):
        Parameter("a", 1.0, 1.0)
    with pytest.raises(ValueError, match="finite"):
        Parameter("a", 0.0, math.inf)
    with pytest.raises(ValueError, match="duplicate"):
        DesignSpace([Parameter("a", 0, 1), Parameter("a", 0, 2)])


def test_finite_task_space() -> None:
    tasks = TaskSpace.finite(["circle", "square"])
    assert tasks.is_finite and tasks.n_tasks == 2 and tasks.encoding_dim == 2
    assert tasks.validate("square") == 1
    assert tasks.validate(np.int64(0)) == 0
    assert tasks.validate(1.0) == 1
    np.testing.assert_array_equal(tasks.encode("square"), [0, 1])
    assert tasks.grid() == [0, 1]
    assert tasks.label(1) == "square"
    draws = {tasks.sample(np.random.default_rng(s)) for s in range(20)}
    assert draws == {0, 1}
    for bad, msg in [
        ("oval", "unknown task 'oval'"),
        (2, r"outside \[0, 1\]"),
        (-1, r"outside \[0, 1\]"),
        (0.5, "not an integer"),
        (True, "name"),
        (None, "name"),
    ]:
        with pytest.raises(ValueError, match=msg):
            tasks.validate(bad)  # type: ignore[arg-type]


def test_interval_task_space() -> None:
    tasks = TaskSpace.interval("l7", 0.01, 0.02, unit="m")
    assert not tasks.is_finite and tasks.encoding_dim == 1
    assert tasks.validate(0.015) == pytest.approx(0.015)
    np.testing.assert_allclose(tasks.encode(0.015), [0.5])
    np.testing.assert_allclose(tasks.grid(3), [0.01, 0.015, 0.02])
    assert tasks.to_unit(0.02) == pytest.approx(1.0)
    assert tasks.from_unit(0.0) == pytest.approx(0.01)
    x = tasks.sample(np.random.default_rng(0))
    assert 0.01 <= x <= 0.02
    with pytest.raises(
        ValueError, match=r"'l7' = 0.03 m is outside .*\[0.01, 0.02\] m"
    ):
        tasks.validate(0.03)
    with pytest.raises(ValueError, match="outside"):
        tasks.validate(math.nan)
    with pytest.raises(ValueError, match="must be a number"):
        tasks.validate("big")
    with pytest.raises(TypeError):
        _ = tasks.names


def test_space_equality_and_serialisation() -> None:
    a = DesignSpace([Parameter("x", 0, 1, "m")])
    b = DesignSpace([Parameter("x", 0, 1, "m")])
    c = DesignSpace([Parameter("x", 0, 2, "m")])
    assert a == b and a != c
    assert TaskSpace.finite(["a", "b"]) == TaskSpace.finite(["a", "b"])
    assert TaskSpace.finite(["a", "b"]) != TaskSpace.interval("t", 0, 1)
