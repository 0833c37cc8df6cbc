"""Type aliases of the public signatures (for type checkers and editors; nothing at run time).

``Progress``: what every long computation accepts as ``progress=``: a callable taking one line
of text, ``"stderr"``, or None (silent).
``ArrayLike``: numpy's array-like (a float, a sequence, an ndarray).
"""

from __future__ import annotations

from typing import Callable, Literal, Union

from numpy.typing import ArrayLike, NDArray

Progress = Union[Callable[[str], None], Literal["stderr"], None]
FloatOrArray = Union[float, NDArray]

__all__ = ["Progress", "ArrayLike", "NDArray", "FloatOrArray"]
