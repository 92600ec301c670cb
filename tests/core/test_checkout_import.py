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



# setuptools' editable finder of another clone, as its generated module installs it: appended to sys.meta_path
# (after the path finder), mapping the three packages to that clone's directories
STAND_IN = '''
import sys, types
mod = types.ModuleType("__editable___other_finder")
sys.modules[mod.__name__] = mod
exec("""
from importlib.util import spec_from_file_location
class OtherFinder:
    mapping = {{"acausal": {other!r} + "/acausal", "acausal.library": {other!r} + "/library",
               "acausal.models": {other!r} + "/models"}}
    @classmethod
    def find_spec(cls, name, path=None, target=None):
        d = cls.mapping.get(name)
        return None if d is None else spec_from_file_location(name, d + "/__init__.py",
                                                              submodule_search_locations=[d])
""", mod.__dict__)
sys.meta_path = [f for f in sys.meta_path if not getattr(f, "__module__", "").startswith("__editable__")]
sys.meta_path.append(mod.OtherFinder)
for k in [k for k in sys.modules if k == "acausal" or k.startswith("acausal.")]:
    del sys.modules[k]
'''

PRINT = '''
import acausal.library.rotational, acausal.models.msl
print(acausal.__file__)
print(acausal.library.rotational.__file__)
print(acausal.models.msl.__file__)
'''


def _other_clone(tmp_path):
    """A clone whose packages raise on import: taking any of them fails the test."""
    other = tmp_path / "other"
    for d in ("acausal", "library", "models"):
        (other / d).mkdir(parents=True)
        (other / d / "__init__.py").write_text("raise ImportError('the other clone was imported')\n")
    return other


def _files(code, cwd):
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=str(cwd))
    assert out.returncode == 0, out.stderr[-2000:]
    return [Path(p).resolve() for p in out.stdout.split()]


def test_another_clones_install_does_not_mix_in_its_library_and_models(tmp_path):
    """An editable install of another clone: `python -m pytest` at this clone's root imports this clone's core
    (the root first on sys.path), and its library and models come from this clone too. (Before session 12 the
    package's finder ran after the installed one, and they came from the other clone.)"""
    code = STAND_IN.format(other=str(_other_clone(tmp_path))) + f"sys.path.insert(0, {str(ROOT)!r})\n" + PRINT
    assert _files(code, tmp_path) == [ROOT / "acausal" / "__init__.py",
                                      ROOT / "library" / "rotational" / "__init__.py",
                                      ROOT / "models" / "msl" / "__init__.py"]


def _installed_copy(tmp_path):
    """The package as an install lays it out (library and models inside acausal/), in a directory that also
    holds a pyproject.toml and top-level library/ and models/ packages of someone else's that raise."""
    import shutil
    site = tmp_path / "site"
    ignore = shutil.ignore_patterns("__pycache__")
    shutil.copytree(ROOT / "acausal", site / "acausal", ignore=ignore)
    shutil.copytree(ROOT / "library", site / "acausal" / "library", ignore=ignore)
    shutil.copytree(ROOT / "models", site / "acausal" / "models", ignore=ignore)
    (site / "pyproject.toml").write_text("[project]\nname = 'someone-else'\n")
    for d in ("library", "models"):
        (site / d).mkdir()
        (site / d / "__init__.py").write_text("raise ImportError('a stray top-level package was imported')\n")
    return site


def test_an_installed_copy_keeps_its_own_library_and_models(tmp_path):
    """The checkout's finder does not take over an installed copy: not one beside stray top-level library/ and
    models/ packages and a pyproject.toml, and not one imported after the checkout's in the same process (its
    modules purged first)."""
    site = _installed_copy(tmp_path)
    code = (STAND_IN.format(other=str(_other_clone(tmp_path)))
            + f"sys.path.insert(0, {str(ROOT)!r})\nimport acausal.library, acausal.models\n"
            + f"assert acausal.library.__file__.startswith({str(ROOT)!r})\n"
            + "for k in [k for k in sys.modules if k == 'acausal' or k.startswith('acausal.')]:\n"
            + "    del sys.modules[k]\n"
            + f"sys.path.remove({str(ROOT)!r})\nsys.path.insert(0, {str(site)!r})\n" + PRINT)
    assert _files(code, tmp_path) == [site / "acausal" / "__init__.py",
                                      site / "acausal" / "library" / "rotational" / "__init__.py",
                                      site / "acausal" / "models" / "msl" / "__init__.py"]


def _old_checkout(tmp_path):
    """A checkout as before session 12: its package's finder for library/ and models/ is appended last."""
    old = tmp_path / "old"
    (old / "acausal").mkdir(parents=True)
    (old / "acausal" / "__init__.py").write_text(
        "import sys\nfrom importlib.util import spec_from_file_location\nfrom pathlib import Path\n"
        "root = Path(__file__).resolve().parent.parent\n"
        "class _CheckoutFinder:\n"
        "    @staticmethod\n"
        "    def find_spec(name, path=None, target=None):\n"
        "        d = {'acausal.library': root / 'library', 'acausal.models': root / 'models'}.get(name)\n"
        "        return None if d is None else spec_from_file_location(\n"
        "            name, d / '__init__.py', submodule_search_locations=[str(d)])\n"
        "sys.meta_path.append(_CheckoutFinder)\n")
    for d in ("library", "models"):
        (old / d).mkdir()
        (old / d / "__init__.py").write_text("")
    (old / "pyproject.toml").write_text("")
    return old


def test_in_checkout_runs_a_script_on_one_checkout_only(tmp_path):
    """benchmarks/in_checkout.py on a checkout from before session 12 beside another clone's editable install:
    the script sees the checkout's library and models (without the wrapper, the other clone's)."""
    old = _old_checkout(tmp_path)
    script = tmp_path / "probe.py"
    script.write_text("import acausal.library, acausal.models\n"
                      "print(acausal.__file__)\nprint(acausal.library.__file__)\nprint(acausal.models.__file__)\n")
    boot = STAND_IN.format(other=str(_other_clone(tmp_path)))
    wrapped = boot + (f"sys.path.insert(0, {str(ROOT / 'benchmarks')!r})\nimport in_checkout\n"
                      f"in_checkout.main([{str(old)!r}, {str(script)!r}])\n")
    assert _files(wrapped, tmp_path) == [old / "acausal" / "__init__.py", old / "library" / "__init__.py",
                                         old / "models" / "__init__.py"]
    # the same without the wrapper takes the other clone's library: the case the wrapper is for
    bare = boot + f"sys.path.insert(0, {str(old)!r})\n" + script.read_text()
    out = subprocess.run([sys.executable, "-c", bare], capture_output=True, text=True, cwd=str(tmp_path))
    assert out.returncode != 0 and "the other clone was imported" in out.stderr
