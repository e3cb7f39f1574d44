"""The inputs already sent: a ring buffer of the last commands, one column per case.

A d-step prediction needs the commands sent but not yet seen in the
measurement; :class:`InputHistory` keeps them for the orientation loop's
controller (:class:`paperlib.orientation.controller.LoopController`) and for the
plants that delay their input (:mod:`paperlib.orientation.plants`).
"""

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["InputHistory"]


class InputHistory:
    """Ring buffer of the last ``capacity`` input vectors (one column per case).

    Stored twice (rows ``p`` and ``p + capacity``) so the latest ``L`` inputs
    are always one contiguous block (:meth:`window`), without copying.
    Before the first :meth:`push` every stored input is 0 (at rest).

    Parameters
    ----------
    capacity : int
        Largest lag that will be asked for [samples] (at least 1 is kept).
    width : int
        Number of cases (columns).
    """

    def __init__(self, capacity: int, width: int) -> None:
        self.capacity = max(int(capacity), 1)
        self._buffer = np.zeros((2 * self.capacity, int(width)))
        self._flat = self._buffer.reshape(-1)
        self._width = int(width)
        self._position = 0
        self._columns = np.arange(int(width))

    def push(self, values: ArrayLike) -> None:
        """Store the newest input of every case.

        Parameters
        ----------
        values : array_like
            Shape ``(width,)`` or a scalar [the input's units, e.g. u or command units].
        """
        p = self._position
        self._buffer[p] = values
        self._buffer[p + self.capacity] = values
        self._position = (p + 1) % self.capacity

    def lag(self, i: ArrayLike) -> np.ndarray:
        """Input ``i`` pushes ago (``i = 1`` is the newest), every case.

        Parameters
        ----------
        i : int or array_like of int
            Lag [samples], ``1 .. capacity``: one for all cases or one per case.

        Returns
        -------
        numpy.ndarray
            Shape ``(width,)`` [the input's units]; a view of the buffer for a scalar ``i``.
        """
        rows = self._position - np.asarray(i) + self.capacity
        if np.ndim(rows) == 0:
            return self._buffer[int(rows)]
        # flat indices: one take is cheaper than 2-D fancy indexing
        return self._flat.take(rows * self._width + self._columns)

    def window(self, length: int) -> np.ndarray:
        """The last ``length`` inputs, oldest first.

        Parameters
        ----------
        length : int
            Number of inputs [samples], ``0 .. capacity``.

        Returns
        -------
        numpy.ndarray
            Shape ``(length, width)``, a view of the buffer [the input's units].
        """
        start = self._position - length + self.capacity
        return self._buffer[start:start + length]
