"""Tests of paperlib.datasets.schema: the data schema and its errors."""

import numpy as np
import pandas as pd
import pytest

from paperlib.datasets.schema import COLUMNS, DataError, check_delay, sampling_time, validate_data


def make(n=20, dt=0.027):
    rng = np.random.default_rng(0)
    data = pd.DataFrame(rng.standard_normal((n, 6)), columns=list(COLUMNS))
    data["t"] = np.arange(n) * dt
    return data


def test_valid_data_is_returned_as_float_in_schema_order():
    data = make()[["theta", "x", "t", "u2", "u1", "y"]]
    data["u1"] = np.arange(20)                       # integers become floats
    clean = validate_data(data)
    assert list(clean.columns) == list(COLUMNS)
    assert all(dtype == np.float64 for dtype in clean.dtypes)
    np.testing.assert_array_equal(clean["u1"], np.arange(20.0))
    assert clean is not data
    assert sampling_time(clean) == pytest.approx(0.027)


@pytest.mark.parametrize(("change", "message"), [
    (lambda d: d.drop(columns="u2"), r"missing \['u2'\]"),
    (lambda d: d.assign(extra=1.0), r"unexpected \['extra'\]"),
    (lambda d: d.iloc[:2], "fewer than the 3 needed"),
    (lambda d: d.assign(x="a"), "non-numeric"),
    (lambda d: d.assign(y=np.r_[np.nan, np.zeros(19)]), "NaN or infinite.*column 'y', row 0"),
    (lambda d: d.assign(theta=np.r_[np.zeros(5), np.inf, np.zeros(14)]), "row 5"),
    (lambda d: d.assign(t=np.r_[np.arange(10), np.arange(10) + 10.5] * 0.027), "non-uniform"),
    (lambda d: d.assign(t=-d["t"]), "non-uniform"),
    (lambda d: d.to_numpy(), "must be a pandas DataFrame"),
])
def test_errors(change, message):
    with pytest.raises(DataError, match=message):
        validate_data(change(make()))


def test_data_error_is_a_value_error():
    assert issubclass(DataError, ValueError)
    with pytest.raises(ValueError, match="my_record has"):
        validate_data(make().iloc[:1], name="my_record")


def test_small_jitter_in_t_is_accepted():
    data = make()
    data.loc[5, "t"] += 1e-6                           # far below UNIFORM_RTOL * dt
    clean = validate_data(data)
    assert clean["t"].iloc[5] == data["t"].iloc[5]     # accepted and kept, not resampled
    assert list(clean.columns) == ["t", "u1", "u2", "x", "y", "theta"]


def test_check_delay():
    assert check_delay(8, 100) == 8 and isinstance(check_delay(8.0, 100), int)
    with pytest.raises(ValueError, match="not smaller than the data"):
        check_delay(100, 100)
    with pytest.raises(ValueError, match="whole number of samples >= 1"):
        check_delay(0, 100)
    with pytest.raises(ValueError, match="whole number"):
        check_delay(2.5, 100)
