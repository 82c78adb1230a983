"""Fréchet distance: closed forms, an independent formula, singular cases, bad input."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from gmpctl.core.errors import InputError
from gmpctl.metrics.fid import Method, frechet_breakdown, frechet_distance


def exact_sample(mu: np.ndarray, variances: np.ndarray, n: int, seed: int) -> np.ndarray:
    """``n`` rows whose sample mean is exactly ``mu`` and sample covariance ``diag(variances)``."""
    rng = np.random.default_rng(seed)
    basis, _ = np.linalg.qr(np.column_stack([np.ones(n), rng.standard_normal((n, mu.size))]))
    centered = basis[:, 1:] * np.sqrt((n - 1) * variances)  # columns orthogonal to ones
    return mu + centered


def independent_fid(x: np.ndarray, y: np.ndarray) -> float:
    """The textbook formula with scipy's sqrtm of the (non-symmetric) product."""
    mu1, mu2 = x.mean(0), y.mean(0)
    s1, s2 = np.atleast_2d(np.cov(x, rowvar=False)), np.atleast_2d(np.cov(y, rowvar=False))
    root = scipy.linalg.sqrtm(s1 @ s2)
    return float(np.sum((mu1 - mu2) ** 2) + np.trace(s1 + s2 - 2.0 * np.real(root)))


@pytest.mark.parametrize("method", ["eigh", "sqrtm"])
def test_identical_sets_give_zero(method: Method) -> None:
    x = np.random.default_rng(0).standard_normal((500, 21))
    assert frechet_distance(x, x.copy(), method) == pytest.approx(0.0, abs=1e-8)


@pytest.mark.parametrize("method", ["eigh", "sqrtm"])
def test_diagonal_gaussians_match_closed_form(method: Method) -> None:
    rng = np.random.default_rng(1)
    mu1, mu2 = rng.standard_normal(6), rng.standard_normal(6)
    s1, s2 = rng.uniform(0.1, 2.0, 6), rng.uniform(0.1, 2.0, 6)
    x, y = exact_sample(mu1, s1, 400, 2), exact_sample(mu2, s2, 300, 3)
    np.testing.assert_allclose(np.cov(x, rowvar=False), np.diag(s1), atol=1e-12)
    closed = np.sum((mu1 - mu2) ** 2) + np.sum(s1 + s2 - 2.0 * np.sqrt(s1 * s2))
    assert frechet_distance(x, y, method) == pytest.approx(closed, abs=1e-6)


@pytest.mark.parametrize(("n", "m", "d"), [(200, 300, 1), (1000, 800, 21), (3000, 2500, 42)])
def test_agrees_with_scipy_sqrtm_formula(n: int, m: int, d: int) -> None:
    rng = np.random.default_rng(d)
    mixing = rng.standard_normal((d, d))
    x = rng.standard_normal((n, d)) @ mixing
    y = 0.3 + 1.2 * rng.standard_normal((m, d)) @ mixing
    expected = independent_fid(x, y)
    assert frechet_distance(x, y) == pytest.approx(expected, rel=1e-9, abs=1e-9)
    assert frechet_distance(x, y, "sqrtm") == pytest.approx(expected, rel=1e-9, abs=1e-9)


def test_is_symmetric_and_non_negative() -> None:
    rng = np.random.default_rng(4)
    x, y = rng.standard_normal((100, 5)), 0.9 * rng.standard_normal((120, 5))
    assert frechet_distance(x, y) == pytest.approx(frechet_distance(y, x), rel=1e-10)
    assert frechet_distance(x, y) >= 0.0


def test_pure_mean_shift_is_squared_distance() -> None:
    x = np.random.default_rng(5).standard_normal((300, 4))
    shift = np.array([0.1, -0.2, 0.3, 0.0])
    assert frechet_distance(x, x + shift) == pytest.approx(float(shift @ shift), abs=1e-10)


@pytest.mark.parametrize("method", ["eigh", "sqrtm"])
def test_constant_joint_gives_finite_result(method: Method) -> None:
    rng = np.random.default_rng(6)
    x, y = rng.standard_normal((400, 8)), 1.3 * rng.standard_normal((500, 8)) + 0.1
    base = frechet_distance(x, y, "eigh")
    x_c, y_c = np.column_stack([x, np.full(400, 0.2)]), np.column_stack([y, np.full(500, 0.5)])
    value = frechet_distance(x_c, y_c, method)
    assert np.isfinite(value)
    tol = 1e-9 if method == "eigh" else 1e-4  # sqrtm needs the eps*I retry here
    assert value == pytest.approx(base + 0.3**2, abs=tol)


@pytest.mark.parametrize("method", ["eigh", "sqrtm"])
def test_rank_deficient_data_is_finite(method: Method) -> None:
    rng = np.random.default_rng(7)
    low = rng.standard_normal((1000, 3)) @ rng.standard_normal((3, 12))  # rank 3 of 12
    few = rng.standard_normal((5, 12))  # fewer frames than dimensions
    for a, b in ((low, low + 0.01), (few, low), (low, few)):
        value = frechet_distance(a, b, method)
        assert np.isfinite(value) and value >= 0.0


def test_identical_rank_deficient_sets_give_zero() -> None:
    rng = np.random.default_rng(8)
    x = rng.standard_normal((300, 2)) @ rng.standard_normal((2, 10))
    assert frechet_distance(x, x) == pytest.approx(0.0, abs=1e-8)


@pytest.mark.parametrize(
    ("x_shape", "y_shape"),
    [((1, 3), (10, 3)), ((10, 3), (1, 3)), ((0, 3), (10, 3)), ((10,), (10, 3)), ((10, 3), (10, 4))],
)
def test_bad_shapes_raise_input_error(x_shape: tuple[int, ...], y_shape: tuple[int, ...]) -> None:
    with pytest.raises(InputError):
        frechet_distance(np.ones(x_shape), np.ones(y_shape))


def test_too_few_frames_message_names_the_requirement() -> None:
    with pytest.raises(InputError, match="at least 2 frames"):
        frechet_distance(np.zeros((1, 4)), np.zeros((5, 4)))


def test_non_finite_and_bad_method_raise_input_error() -> None:
    x = np.ones((5, 2))
    with pytest.raises(InputError):
        frechet_distance(np.full((5, 2), np.nan), x)
    with pytest.raises(InputError):
        frechet_distance(x, x, "svd")  # type: ignore[arg-type]


def test_the_breakdown_names_the_feature_that_differs() -> None:
    rng = np.random.default_rng(0)
    x = rng.normal(size=(20000, 3))
    y = rng.normal(size=(20000, 3))
    x[:, 1] = 3.0 * x[:, 1] + 0.5  # feature "b": shifted by 0.5 and 3x as wide
    out = frechet_breakdown(x, y, ["a", "b", "c"])
    assert out["distance"] == pytest.approx(frechet_distance(x, y))
    top = out["features"][0]
    assert top["feature"] == "b"
    # independent features: b's share is its 1-D distance, 0.5^2 + (3 - 1)^2
    assert top["drop"] == pytest.approx(0.25 + 4.0, rel=0.05)
    assert top["mean_term"] == pytest.approx(0.25, abs=0.05)
    assert top["std"] == pytest.approx([3.0, 1.0], rel=0.05)
    assert out["mean_term"] + out["covariance_term"] == pytest.approx(out["distance"])
    assert all(abs(r["drop"]) < 0.05 for r in out["features"][1:])
    with pytest.raises(InputError, match="expected equal"):
        frechet_breakdown(x, y, ["a", "b"])
