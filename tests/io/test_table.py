"""The numeric CSV reader and the fast fixed-point writer."""

import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from magfree.inputs.quality import MagfreeWarning
from magfree.io.csvformat import format_rows
from magfree.io.table import read_table, write_table


def _python_format(data, decimals):
    return "".join(
        ",".join(f"{v:.{d}f}" for v, d in zip(row, decimals, strict=True)) + "\n" for row in data
    )


def test_format_rows_equals_python_formatting():
    rng = np.random.default_rng(3)
    data = rng.normal(size=(500, 6)) * np.array([1e-3, 1.0, 30.0, 400.0, 5e4, 2e6])
    decimals = [9, 6, 4, 3, 1, 0]
    data[::7] = np.round(data[::7], 2)  # values with trailing zeros
    fast = format_rows(data, decimals).decode()
    slow = _python_format(data, decimals)
    # identical except that -0.000 is written 0.000 and exact ties may round the other way
    a = np.array([[float(v) for v in line.split(",")] for line in fast.splitlines()])
    b = np.array([[float(v) for v in line.split(",")] for line in slow.splitlines()])
    assert np.all(np.abs(a - b) <= 10.0 ** -np.array(decimals) * 1.0001)
    fields = [
        (x, y)
        for lf, ls in zip(fast.split(), slow.split(), strict=True)
        for x, y in zip(lf.split(","), ls.split(","), strict=True)
    ]
    assert sum(x != y for x, y in fields) < 0.02 * len(fields)


def test_format_rows_special_values_and_large_numbers():
    data = np.array([[np.nan, np.inf, -np.inf, -0.25, 1e300]])
    text = format_rows(data, [3, 3, 3, 3, 3]).decode()
    assert text.startswith("nan,inf,-inf,-0.250,1")
    assert float(text.split(",")[-1]) == 1e300


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.floats(allow_nan=True, allow_infinity=True, width=64),
        min_size=1,
        max_size=30,
    ),
    st.integers(0, 12),
)
def test_format_rows_round_trips_within_its_decimals(values, decimals):
    x = np.array(values)[:, None]
    text = format_rows(x, [decimals]).decode()
    back = np.array([float(v) for v in text.split()])
    finite = np.isfinite(x[:, 0])
    assert np.array_equal(np.isnan(back), np.isnan(x[:, 0]))
    assert np.array_equal(back[~finite & ~np.isnan(x[:, 0])], x[~finite & ~np.isnan(x[:, 0]), 0])
    tol = 0.5 * 10.0**-decimals + np.abs(x[finite, 0]) * 4e-16
    assert np.all(np.abs(back[finite] - x[finite, 0]) <= tol * 1.001)


def test_write_then_read_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    data = rng.normal(size=(200, 4))
    data[10:15, 1] = np.nan
    p = write_table(tmp_path / "x.csv", ["t", "a", "b", "c"], data, [6, 9, 9, 9], ["made here"])
    t = read_table(p)
    assert t.names == ["t", "a", "b", "c"] and t.comments == ["# made here"]
    assert t.first_line == 3 and t.lines_exact
    assert np.allclose(t.data, data, atol=5e-7, equal_nan=True)
    assert np.isnan(t.data[10:15, 1]).all()


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("a,b\n1,2\n3,4\n", [[1, 2], [3, 4]]),
        ("a;b\n1,5;2\n3;4,25\n", [[1.5, 2], [3, 4.25]]),  # decimal commas
        ("a\tb\n1\t2\n", [[1, 2]]),
        ("a b\n1 2\n3   4\n", [[1, 2], [3, 4]]),
        ('"a","b"\n"1","2"\n', [[1, 2]]),
        ("# comment\n\na,b\r\n1,2\r\n", [[1, 2]]),
        ("\ufeffa,b\n1,2\n", [[1, 2]]),
        ("a,b,\n1,2,\n", [[1, 2]]),
    ],
)
def test_reads_common_dialects(tmp_path, text, expected):
    p = tmp_path / "d.csv"
    p.write_text(text, encoding="utf-8")
    t = read_table(p)
    assert t.names == ["a", "b"]
    assert np.array_equal(t.data, np.array(expected, float))


def test_missing_values_are_nan_and_rows_are_kept(tmp_path):
    p = tmp_path / "m.csv"
    p.write_text("a,b,c\n1,,3\n,NA,null\n4,5,6\n7,-,nan\n")
    t = read_table(p)
    assert t.n == 4
    assert np.isnan(t.data[0, 1]) and np.isnan(t.data[1]).all() and np.isnan(t.data[3, 1:]).all()
    assert t.data[2].tolist() == [4, 5, 6]
    assert t.where(np.array([1, 2])) == "lines 3–4"


def test_rate_comment(tmp_path):
    p = tmp_path / "r.csv"
    p.write_text("# sampling frequency: 40\n# units\na\n1\n")
    assert read_table(p).rate_comment() == 40.0


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "empty"),
        ("   \n\n", "empty"),
        ("# only a comment\n", "no header row"),
        ("1,2,3\n4,5,6\n", "holds numbers, not column names"),
        ("a,b\n", "no data rows"),
        ("a,b\n1,2\n3\n", "line 3 has 1 values, the header has 2 columns"),
        ("a,b\n1,2\n3,x\n", "line 3: 'x' in column 'b' is not a number"),
        ("a,,b\n1,2,3\n", "empty column name"),
    ],
)
def test_bad_files_give_one_line_errors(tmp_path, text, message):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(ValueError, match=message) as info:
        read_table(p)
    assert "\n" not in str(info.value) and str(p) in str(info.value)


def test_missing_binary_and_folder(tmp_path):
    with pytest.raises(ValueError, match="no such file"):
        read_table(tmp_path / "nope.csv")
    with pytest.raises(ValueError, match="is a folder"):
        read_table(tmp_path)
    p = tmp_path / "bin.csv"
    p.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(ValueError, match="binary"):
        read_table(p)


@settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(st.binary(max_size=300) | st.text(alphabet=',;\t\n #-.e0123456789abtnNA"', max_size=200))
def test_fuzz_reader_fails_only_with_value_error(tmp_path, content):
    p = tmp_path / "fuzz.csv"
    if isinstance(content, str):
        p.write_text(content, encoding="utf-8")
    else:
        p.write_bytes(content)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", MagfreeWarning)  # e.g. a preamble skipped: reported
            t = read_table(p)
    except ValueError as exc:
        assert "\n" not in str(exc)
    else:
        assert t.data.ndim == 2 and t.data.shape[1] == len(t.names) and t.n > 0
