"""The texts of a bulk run's words, made into strings only when first asked for: resolution
reads the words' keys (:func:`.bulk_words.name_keys`) instead, so a big mesh's vertex names and
contours usually never become strings at all."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import cast, overload

import numpy as np


class LazyTexts(Sequence[str]):
    """A sequence of strings of a known length, made by one call when first needed."""

    __slots__ = ("_make", "_n", "_texts")

    def __init__(self, n: int, make: Callable[[], list[str]]) -> None:
        self._make: Callable[[], list[str]] | None = make
        self._n = n
        self._texts: list[str] | None = None

    def _list(self) -> list[str]:
        if self._texts is None:
            assert self._make is not None  # dropped only once the texts are made
            self._texts, self._make = self._make(), None
        return self._texts

    def __len__(self) -> int:
        return self._n

    @overload
    def __getitem__(self, k: int) -> str: ...
    @overload
    def __getitem__(self, k: slice) -> list[str]: ...
    def __getitem__(self, k: int | slice) -> str | list[str]:
        return self._list()[k]

    def __iter__(self) -> Iterator[str]:
        return iter(self._list())

    def __eq__(self, other: object) -> bool:
        return list(self) == list(cast("Iterable[object]", other))  # (a TypeError if not)

    # unhashable, as a list is: typeshed types list's __hash__ with the same ignore
    __hash__ = None  # type: ignore[assignment]


def names(b: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> LazyTexts:
    """The words ``b[starts[k]:ends[k]]``, as strings when first asked for."""
    return LazyTexts(len(starts), lambda: words(b, starts, ends))


def contours(b: np.ndarray, opens: np.ndarray, closes: np.ndarray) -> LazyTexts:
    """The contour texts of a bulk run's faces: the text between each face's parentheses."""

    def make() -> list[str]:
        texts = pick(b, opens + 1, closes, ord(")")).decode("ascii").split(")")
        texts.pop()
        return texts

    return LazyTexts(len(opens), make)


def pick(b: np.ndarray, starts: np.ndarray, ends: np.ndarray, sep: int) -> bytes:
    """The ranges ``b[starts[k]:ends[k]]``, each followed by the byte ``sep``, one after the
    other (each range's next byte, ``b[ends[k]]``, must exist; it is replaced by ``sep``)."""
    lens = ends - starts + 1
    offs = np.cumsum(lens) - lens  # where each range starts in the result
    idx = np.repeat(starts - offs, lens)
    idx += np.arange(len(idx))
    out: np.ndarray = b[idx]
    out[offs + lens - 1] = sep
    return out.tobytes()


def words(b: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> list[str]:
    """The words ``b[starts[k]:ends[k]]`` as strings, in order."""
    if not len(starts):
        return []
    return pick(b, starts, ends, 32).decode("ascii").split()


def optional(b: np.ndarray, starts: np.ndarray, ends: np.ndarray, word: np.ndarray,
             present: np.ndarray, distinct: set[str | None] | None = None) -> list[str | None]:
    """Per statement, the word at index ``word`` where ``present``, else None; the distinct
    values (None too if one is absent) are added to ``distinct`` if given (a set of the
    words found is much smaller to make than one of the whole list)."""
    n = len(present)
    if distinct is not None:
        distinct.update(() if present.all() else (None,))
    if not present.any():
        return [None] * n
    found = words(b, starts[word[present]], ends[word[present]])
    if distinct is not None:
        distinct.update(found)
    if present.all():
        return cast("list[str | None]", found)  # (not changed after)
    out: list[str | None] = [None] * n
    for k, w in zip(np.flatnonzero(present).tolist(), found, strict=True):
        out[k] = w
    return out
