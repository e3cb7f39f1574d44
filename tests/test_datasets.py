"""The shipped datasets: reproducible bytes, the reader's errors, and the calibration."""

import hashlib

import numpy as np
import pytest

from paperlib import datasets, identify, paper
from paperlib.datasets import paths
from paperlib.datasets.schema import DataError


@pytest.mark.parametrize("name", datasets.NAMES)
def test_regenerates_bit_for_bit(name):
    meta = datasets.metadata(name)
    data, fresh = datasets.generate(name)
    shipped = (paths.DATA / meta["file"]).read_bytes()
    assert hashlib.sha256(shipped).hexdigest() == meta["sha256"]
    assert datasets.to_csv_bytes(data) == shipped
    assert fresh == meta


def test_load_gives_the_schema_and_lengths():
    step = datasets.load("step_response")
    ident = datasets.load("prbs_identification")
    valid = datasets.load("validation_trajectory")
    for data in (step, ident, valid):
        assert list(data.columns) == ["t", "u1", "u2", "x", "y", "theta"]
        assert np.diff(data["t"].to_numpy()) == pytest.approx(paper.DT)
        assert data.attrs["metadata"]["dt"] == paper.DT
    assert ident["t"].iloc[-1] >= 60.0
    assert set(ident["u1"]) == {-10.0, 10.0} and set(ident["u2"]) == {-10.0, 10.0}
    assert 20.0 <= valid["t"].iloc[-1] <= 30.0


def test_step_response_looks_like_fig4():
    data = datasets.load("step_response")
    assert data["t"].iloc[-1] == pytest.approx(2.5, abs=0.03)
    before = data[data["u1"] == 0]
    assert before["t"].iloc[-1] == pytest.approx(0.2, abs=0.03)
    assert data[["x", "y"]].min().min() >= 0 and data[["x", "y"]].max().max() <= 400
    assert data["theta"].between(2.2, 3.0).all()


def test_step_response_dead_time_is_8_samples():
    data = datasets.load("step_response")
    k0 = int(np.argmax(data["u1"].to_numpy() > 0))
    x = data["x"].to_numpy()
    rest = x[:k0 + 1]
    moved = np.abs(x - rest.mean()) > max(3 * rest.std(), 1.5)
    delay = int(np.argmax(moved)) - k0
    assert delay == paper.DELAY
    assert delay * paper.DT == pytest.approx(paper.DEAD_TIME_S, abs=paper.DT / 2)


def test_validation_trajectory_crosses_the_field_without_collisions():
    data = datasets.load("validation_trajectory")
    assert data.attrs["metadata"]["collisions"] == 0
    assert data["x"].between(0, 350).all() and data["y"].between(0, 200).all()
    assert np.ptp(data["x"]) > 200 and np.ptp(data["y"]) > 100


def test_els_on_shipped_prbs_lands_near_eq5():
    model = identify.fit_els(datasets.load("prbs_identification"), delay=paper.DELAY,
                             iterations=paper.ELS_ITERATIONS)
    fitted, target = model.coefficients, paper.COEFFICIENTS
    assert np.all(np.abs(fitted.loc[["a1", "a2"]] - target.loc[["a1", "a2"]]) < 0.05)
    ratio = fitted.loc[["b1", "b2"]] / target.loc[["b1", "b2"]]
    assert np.all(np.abs(ratio - 1) < 0.25), ratio


def test_estimate_delay_on_shipped_step_is_215_ms():
    data = datasets.load("step_response")
    dead_time = identify.estimate_delay(data["t"], data[["u1", "u2"]], data[["x", "y", "theta"]])
    assert dead_time == pytest.approx(paper.DEAD_TIME_S, abs=paper.DT / 2)


def test_load_unknown_name_lists_the_names():
    with pytest.raises(ValueError, match="prbs_identification"):
        datasets.load("prbs")


def test_load_refuses_a_modified_file(tmp_path):
    datasets.write("step_response", tmp_path)
    path = tmp_path / "step_response.csv"
    assert datasets.load("step_response", tmp_path)["x"].iloc[0] > 0
    path.write_bytes(path.read_bytes().replace(b"0.000,", b"0.001,", 1))
    with pytest.raises(DataError, match="sidecar"):
        datasets.load("step_response", tmp_path)
    assert datasets.check(tmp_path, regenerate=False)


def test_check_passes_on_the_shipped_files():
    assert datasets.check(regenerate=False) == []
    assert datasets.main(["--check"]) == 0


def _csv(tmp_path, text, name="mine.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_read_accepts_a_good_csv(tmp_path):
    path = _csv(tmp_path, "theta,t,u1,u2,x,y\n0.1,0.0,1,2,3,4\n0.2,0.027,1,2,3,4\n"
                          "0.3,0.054,1,2,3,4\n")
    data = datasets.read(path)
    assert list(data.columns) == ["t", "u1", "u2", "x", "y", "theta"]
    assert data["theta"].tolist() == [0.1, 0.2, 0.3]


def test_read_errors(tmp_path):
    with pytest.raises(ValueError, match="no CSV file"):
        datasets.read(tmp_path / "absent.csv")
    with pytest.raises(FileNotFoundError):
        datasets.read(tmp_path / "absent.csv")
    missing = _csv(tmp_path, "t,u1,u2,x,y\n0,1,2,3,4\n0.027,1,2,3,4\n0.054,1,2,3,4\n")
    with pytest.raises(DataError, match="missing \\['theta'\\]"):
        datasets.read(missing)
    nan = _csv(tmp_path, "t,u1,u2,x,y,theta\n0,1,2,3,4,0\n0.027,1,2,,4,0\n0.054,1,2,3,4,0\n")
    with pytest.raises(DataError, match="NaN"):
        datasets.read(nan)
    uneven = _csv(tmp_path, "t,u1,u2,x,y,theta\n0,1,2,3,4,0\n0.027,1,2,3,4,0\n0.1,1,2,3,4,0\n")
    with pytest.raises(DataError, match="non-uniform"):
        datasets.read(uneven)
    empty = _csv(tmp_path, "")
    with pytest.raises(DataError, match="not a readable CSV"):
        datasets.read(empty)
    text = _csv(tmp_path, "t,u1,u2,x,y,theta\n0,1,2,3,4,a\n0.027,1,2,3,4,b\n0.054,1,2,3,4,c\n")
    with pytest.raises(DataError, match="non-numeric"):
        datasets.read(text)


def test_to_csv_bytes_refuses_fractional_pixels():
    data = datasets.load("step_response")
    data.loc[3, "x"] = 10.5
    with pytest.raises(DataError, match="whole numbers"):
        datasets.to_csv_bytes(data)


def test_the_shipped_prbs_inputs_are_one_sequence_shifted_as_described():
    data = datasets.load("prbs_identification")
    u1, u2 = data["u1"].to_numpy(), data["u2"].to_numpy()
    assert np.array_equal(u2[252:], u1[:-252])
    assert "delayed by 252 samples" in datasets.metadata("prbs_identification")["description"]
