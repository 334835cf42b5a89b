"""Complex numbers as the server writes them: ``[re, im]`` pairs (a bare
number is accepted as a real input, api/openapi.json). Results stay plain
JSON; these convert when a script wants Python's complex."""
from __future__ import annotations


def to_complex(value) -> complex:
    """[re, im] (or a bare number) -> complex."""
    if isinstance(value, (int, float, complex)):
        return complex(value)
    re, im = value
    return complex(re, im)


def to_complexes(values) -> list:
    """A vector of [re, im] pairs -> a list of complex."""
    return [to_complex(v) for v in values]


def from_complex(value: complex) -> list:
    """complex -> [re, im], for request bodies."""
    value = complex(value)
    return [value.real, value.imag]
