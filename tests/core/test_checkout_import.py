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


OTHER = """
import sys
from importlib.machinery import PathFinder
from importlib.util import spec_from_file_location

class OtherClone:
    # what setuptools' editable finder of another clone does: map the three packages to that clone's dirs
    mapping = {{'acausal': {other!r} + '/acausal', 'acausal.library': {other!r} + '/library',
               'acausal.models': {other!r} + '/models'}}

    @classmethod
    def find_spec(cls, name, path=None, target=None):
        d = cls.mapping.get(name)
        if d is None:
            return None
        return spec_from_file_location(name, d + '/__init__.py', submodule_search_locations=[d])

sys.meta_path.insert(0, OtherClone)
for k in [k for k in sys.modules if k == 'acausal' or k.startswith('acausal.')]:
    del sys.modules[k]
# this clone's core, as `python -m pytest` at its root imports it (the root first on sys.path)
import importlib.util
spec = importlib.util.spec_from_file_location('acausal', {root!r} + '/acausal/__init__.py',
                                              submodule_search_locations=[{root!r} + '/acausal'])
mod = importlib.util.module_from_spec(spec)
sys.modules['acausal'] = mod
spec.loader.exec_module(mod)
import acausal.library.rotational, acausal.models.msl
print(acausal.__file__)
print(acausal.library.rotational.__file__)
print(acausal.models.msl.__file__)
"""


def test_another_clones_install_does_not_mix_in_its_library_and_models(tmp_path):
    """An environment with an editable install of another clone: this clone's core maps library/ and models/
    from this clone. The other clone's packages would raise on import, so taking them fails the test."""
    other = tmp_path / "other"
    for d in ("acausal", "library", "models", "library/rotational", "models/msl"):
        (other / d).mkdir(parents=True, exist_ok=True)
        (other / d / "__init__.py").write_text("raise ImportError('the other clone was imported')\n")
    out = subprocess.run([sys.executable, "-c", OTHER.format(root=str(ROOT), other=str(other))],
                         capture_output=True, text=True, cwd=str(tmp_path))
    assert out.returncode == 0, out.stderr[-2000:]
    assert [Path(p).resolve() for p in out.stdout.split()] == [ROOT / "acausal" / "__init__.py",
                                                              ROOT / "library" / "rotational" / "__init__.py",
                                                              ROOT / "models" / "msl" / "__init__.py"]


BOOT = """
import sys, types
from importlib.util import spec_from_file_location
# an editable install of another clone: setuptools' finder, a class of a module named __editable___*_finder
mod = types.ModuleType('__editable___other_finder')
sys.modules[mod.__name__] = mod
exec('''
from importlib.util import spec_from_file_location
class OtherFinder:
    mapping = {{'acausal': {other!r} + '/acausal', 'acausal.library': {other!r} + '/library',
               'acausal.models': {other!r} + '/models'}}
    @classmethod
    def find_spec(cls, name, path=None, target=None):
        d = cls.mapping.get(name)
        return None if d is None else spec_from_file_location(name, d + '/__init__.py',
                                                              submodule_search_locations=[d])
''', mod.__dict__)
sys.meta_path.insert(0, mod.OtherFinder)
sys.path.insert(0, {root!r} + '/benchmarks')
import in_checkout
in_checkout.main([{root!r}, {script!r}])
"""


def test_in_checkout_runs_a_script_on_one_checkout_only(tmp_path):
    """benchmarks/in_checkout.py drops another clone's editable finder: the script sees this checkout's core,
    library and models (the other clone's packages raise on import)."""
    other = tmp_path / "other"
    for d in ("acausal", "library", "models"):
        (other / d).mkdir(parents=True)
        (other / d / "__init__.py").write_text("raise ImportError('the other clone was imported')\n")
    script = tmp_path / "probe.py"
    script.write_text("import acausal.library.rotational, acausal.models.msl\n"
                      "print(acausal.__file__)\nprint(acausal.library.rotational.__file__)\n"
                      "print(acausal.models.msl.__file__)\n")
    out = subprocess.run([sys.executable, "-c", BOOT.format(root=str(ROOT), other=str(other), script=str(script))],
                         capture_output=True, text=True, cwd=str(tmp_path))
    assert out.returncode == 0, out.stderr[-2000:]
    assert [Path(p).resolve() for p in out.stdout.split()] == [ROOT / "acausal" / "__init__.py",
                                                              ROOT / "library" / "rotational" / "__init__.py",
                                                              ROOT / "models" / "msl" / "__init__.py"]
