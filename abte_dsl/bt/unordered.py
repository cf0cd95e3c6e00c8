"""The order in which a ``std::unordered_map<std::string, …>`` of libstdc++ (the C++ library BT.CPP's
Linux builds use) lists its keys: BT.CPP keeps a node's ports in such maps, and writes them in that order
(``WriteTreeToXML``, so every ``.btlog`` and the tree Groot2 is sent), so writing the same bytes means
listing them the same way.

The order follows from three things libstdc++ does: it hashes a string with ``std::_Hash_bytes`` (a 64-bit
MurmurHash2) seeded ``0xc70f6907``; it keeps every element in one singly linked list, a bucket's elements
together, a new element put first in its bucket or, in an empty bucket, first in the list; and it grows
the bucket count through its prime list (``_Prime_rehash_policy``, load factor 1), relinking the elements
in list order as it does. :class:`UnorderedMap` replays that, for a map built element by element
(``insert``, ``operator[]``) or from a list of known length (an initializer list, as ``providedPorts()``
returns).
"""

from __future__ import annotations

from bisect import bisect_left
from collections.abc import Iterable, Iterator

_MASK = (1 << 64) - 1
_MUL = (0xC6A4A793 << 32) + 0x5BD1E995
_SEED = 0xC70F6907
# libstdc++'s __fast_bkt (bucket counts for fewer than 14 elements) and the head of its __prime_list
_FAST = (2, 2, 2, 3, 5, 5, 7, 7, 11, 11, 11, 11, 13, 13)
_PRIMES = (2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53, 59, 61, 67, 71, 73, 79, 83, 89, 97, 103,
           109, 113, 127, 137, 139, 149, 157, 167, 179, 193, 199, 211, 227, 241, 257, 277, 293, 313, 337, 359,
           383, 409, 439, 467, 503, 541, 577, 619, 661, 709, 761, 823, 887, 953, 1031)


def _shift_mix(v: int) -> int:
    return v ^ (v >> 47)


def hash_string(text: str) -> int:
    """``std::hash<std::string>`` of libstdc++ on a 64-bit machine (``_Hash_bytes``, little-endian)."""
    data = text.encode("utf-8")
    n = len(data)
    whole = n & ~7
    h = (_SEED ^ (n * _MUL)) & _MASK
    for i in range(0, whole, 8):
        h ^= (_shift_mix((int.from_bytes(data[i:i + 8], "little") * _MUL) & _MASK) * _MUL) & _MASK
        h = (h * _MUL) & _MASK
    if n & 7:
        h ^= int.from_bytes(data[whole:], "little")
        h = (h * _MUL) & _MASK
    return _shift_mix((_shift_mix(h) * _MUL) & _MASK)


class UnorderedMap:
    """The keys of a map in its iteration order (:meth:`__iter__`), as libstdc++ links them: ``sized`` is
    the element count a map built from a list is created for (its bucket count is chosen for them)."""

    def __init__(self, keys: Iterable[str] = (), sized: int | None = None):
        self.buckets, self.next_resize = 1, 0
        self.keys: list[str] = []  # the list; each bucket's elements are contiguous in it
        if sized:
            self.buckets = max(self.buckets, self._next_bucket_count(sized))
        for key in keys:
            self.insert(key)

    @classmethod
    def from_list(cls, keys: Iterable[str]) -> UnorderedMap:
        """A map constructed from a list (``PortsList{a, b, c}``)."""
        keys = list(keys)
        return cls(keys, sized=len(keys))

    def _next_bucket_count(self, n: int) -> int:
        """``_Prime_rehash_policy::_M_next_bkt``, which also sets the size at which to grow next."""
        if n < len(_FAST):
            if n == 0:
                return 1
            self.next_resize = _FAST[n]
            return _FAST[n]
        i = bisect_left(_PRIMES, n, 6)
        if i >= len(_PRIMES):
            raise ValueError(f"a map of {n} buckets is beyond this model of libstdc++'s prime list")
        self.next_resize = _PRIMES[i]
        return _PRIMES[i]

    def _bucket(self, key: str) -> int:
        return hash_string(key) % self.buckets

    def insert(self, key: str) -> None:
        """``insert`` (nothing when ``key`` is there): grow first if the policy says so, then link."""
        if key in self.keys:
            return
        n = len(self.keys)
        if n + 1 > self.next_resize:  # _M_need_rehash
            least = max(n + 1, 0 if self.next_resize else 11)
            if least >= self.buckets:
                self._rehash(self._next_bucket_count(max(least + 1, self.buckets * 2)))
            else:
                self.next_resize = self.buckets
        self._link(key)

    def _link(self, key: str) -> None:
        """First in its bucket, or first in the list when its bucket is empty."""
        bucket = self._bucket(key)
        first = next((i for i, k in enumerate(self.keys) if self._bucket(k) == bucket), 0)
        self.keys.insert(first, key)

    def _rehash(self, buckets: int) -> None:
        """``_M_rehash_aux``: the elements relinked into the new buckets in their list order."""
        old, self.buckets, self.keys = self.keys, buckets, []
        for key in old:
            self._link(key)

    def __iter__(self) -> Iterator[str]:
        return iter(self.keys)

    def __contains__(self, key: str) -> bool:
        return key in self.keys

    def __len__(self) -> int:
        return len(self.keys)
