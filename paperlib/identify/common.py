"""Shared pieces of the estimators: input checks and the rank-deficiency message."""


#: Lagged outputs in every line of eq. (4).
NA = 2
#: How the inputs of each line are multiplied (eq. 4).
INPUT_FACTOR = {"x": "cos(theta[k-1])", "y": "sin(theta[k-1])", "theta": "1"}
EXCITE = ("excite both inputs independently, e.g. with paperlib.signals.prbs(n, amplitude, "
          "seed=...) using a different seed for u1 and u2")

__all__ = ["EXCITE", "INPUT_FACTOR", "NA", "check_count", "column_names"]


def check_count(value, name, minimum):
    """``value`` as an int, or a ValueError if it is not a whole number >= ``minimum``."""
    if isinstance(value, bool) or int(value) != value or value < minimum:
        raise ValueError(f"{name} must be a whole number >= {minimum}, got {value!r}.")
    return int(value)


def column_names(line, na=NA, q=0):
    """Names of the regressors of one line: lagged outputs, inputs, lagged residuals."""
    f = INPUT_FACTOR[line]
    inputs = [f"u{i}[k-d]" + ("" if f == "1" else f"*{f}") for i in (1, 2)]
    return [f"{line}[k-{j}]" for j in range(1, na + 1)] + inputs + \
        [f"e[k-{j}]" for j in range(1, q + 1)]
