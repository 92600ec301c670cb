"""`acausal.library` and `acausal.models` from a source checkout without an install that maps them (the
repository root's `library/` and `models/`, pyproject's package-dir): `acausal._CheckoutFinder`."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

PROBE = """
import sys
# drop every finder an install added (setuptools' editable finder maps acausal.library to its own clone)
# (its finder is a class in a module named __editable___<dist>_finder)
sys.meta_path = [f for f in sys.meta_path if not getattr(f, '__module__', '').startswith('__editable__')]
for k in [k for k in sys.modules if k == 'acausal' or k.startswith('acausal.')]:
    del sys.modules[k]
sys.path.insert(0, {root!r})
import acausal.library.rotational, acausal.models.msl
print(acausal.__file__)
print(acausal.library.rotational.__file__)
print(acausal.models.msl.__file__)
"""


def test_library_and_models_import_from_the_checkout():
    out = subprocess.run([sys.executable, "-c", PROBE.format(root=str(ROOT))], capture_output=True, text=True,
                         check=True, cwd=str(ROOT)).stdout.split()
    assert [Path(p).resolve() for p in out] == [ROOT / "acausal" / "__init__.py",
                                                 ROOT / "library" / "rotational" / "__init__.py",
                                                 ROOT / "models" / "msl" / "__init__.py"]
