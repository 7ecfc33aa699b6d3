"""Whether a function gives the same bits on every call, wherever numpy's arrays land."""

import numpy as np


def same_bits_every_call(f, *args, calls=300):
    """Whether ``f(*args)`` gives the same bits on every call, with allocations of
    varied sizes between the calls (so numpy's temporaries land at varied places)."""
    rng = np.random.default_rng(0)
    first = f(*args)
    kept = []
    for _ in range(calls):
        kept.append(np.empty(int(rng.integers(1, 40000))))  # moves where the next arrays go
        if len(kept) > 20:
            kept.pop(int(rng.integers(len(kept))))
        if not np.array_equal(f(*args), first):
            return False
    return True
