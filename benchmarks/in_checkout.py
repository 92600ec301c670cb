"""Run a script with acausal (its core, `acausal.library` and `acausal.models`) imported from one checkout only.

    python benchmarks/in_checkout.py CHECKOUT SCRIPT [ARGS ...]

For A/B comparisons against an older checkout (`fingerprint.py`, `event_overhead.py`): an environment with
an editable install maps `acausal.library` and `acausal.models` to the installed clone. Since session 12 the
package maps them from the checkout its core is imported from, but a checkout from before takes them from the
editable install, so its core would run the other clone's library and models. This wrapper drops the
editable install's finder (and any package finder left from an earlier import of acausal), puts SCRIPT's
directory and CHECKOUT first on `sys.path`, as `python SCRIPT` would with CHECKOUT on PYTHONPATH, and runs
SCRIPT as `__main__`. Processes the script starts itself (`event_overhead.py --first-call`) are not covered:
they load the editable install's finder again.
"""

from __future__ import annotations

import runpy
import sys
from pathlib import Path


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    if len(argv) < 2:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    root, script = argv[0], argv[1]
    sys.meta_path = [f for f in sys.meta_path if not getattr(f, "__module__", "").startswith("__editable__")
                     and type(f).__name__ != "_CheckoutFinder"]
    for k in [k for k in sys.modules if k == "acausal" or k.startswith("acausal.")]:
        del sys.modules[k]
    sys.path[0] = str(Path(script).resolve().parent)      # as `python SCRIPT` has it (not this file's dir)
    sys.path.insert(0, root)
    sys.argv = [script] + argv[2:]
    runpy.run_path(script, run_name="__main__")
    return 0


if __name__ == "__main__":
    sys.exit(main())
