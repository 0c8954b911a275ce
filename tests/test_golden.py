"""The base stays bitwise: every case of :mod:`tests.golden` against its committed digests.

A case whose numbers change on purpose is rewritten with ``python -m tests.golden --write`` in
a commit that names it and says why; any other difference is a regression.
"""

from __future__ import annotations

import json

import pytest

from tests import golden

EXPECTED = json.loads(golden.HASHES.read_text())
COMPUTED_ON = EXPECTED.pop(golden.VERSIONS)
CASES = dict(golden.cases())


def test_every_case_has_digests():
    assert sorted(CASES) == sorted(EXPECTED), "rewrite tests/golden_hashes.json for new cases"


@pytest.mark.parametrize("name", sorted(CASES))
def test_bitwise(name):
    here = golden.stack_versions()
    if here != COMPUTED_ON:  # another MuJoCo, numba or numpy may round otherwise
        pytest.skip(f"the digests were computed on {COMPUTED_ON}, this is {here}: check the "
                    "numbers on the new stack, then python -m tests.golden --write")
    digests = CASES[name]()
    expected = EXPECTED.get(name)
    assert expected is not None, f"{name}: no committed digests"
    changed = sorted(key for key in set(digests) | set(expected)
                     if digests.get(key) != expected.get(key))
    assert not changed, f"{name}: not bitwise the base in {', '.join(changed)}"
