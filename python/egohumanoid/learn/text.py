"""Instruction features without a vocabulary download: a hashed bag of words and word bigrams.

``encode(text)`` -> int64 bucket ids (sorted, unique) in [1, num_buckets); 0 is the padding id.
The hash is a stable one (blake2b), not Python's salted ``hash``, so a checkpoint means the same
thing in every process. Words are lower-cased runs of letters and digits.
"""

from __future__ import annotations

import hashlib
import re

import numpy as np

_WORD = re.compile(r"[a-z0-9]+")


def words(text: str) -> list[str]:
    return _WORD.findall(text.lower())


def _bucket(token: str, num_buckets: int) -> int:
    h = int.from_bytes(hashlib.blake2b(token.encode(), digest_size=8).digest(), "little")
    return 1 + h % (num_buckets - 1)


def encode(text: str, num_buckets: int, max_tokens: int) -> np.ndarray:
    """(max_tokens,) int64 bucket ids of the words and bigrams of ``text``, zero-padded."""
    w = words(text)
    toks = w + [f"{a}_{b}" for a, b in zip(w, w[1:])]
    ids = sorted({_bucket(t, num_buckets) for t in toks})[:max_tokens]
    out = np.zeros(max_tokens, dtype=np.int64)
    out[: len(ids)] = ids
    return out
