"""Memos kept on a compiled model (`CompiledModel._memo`) that hold what only this process can use."""

from __future__ import annotations


class ProcessLocal(dict):
    """A memo that does not travel: pickled empty. For what cannot be pickled or means nothing in another
    process: CasADi graphs (they cannot be pickled without a context), machine addresses of compiled
    functions; a sweep worker that unpickles a compiled model rebuilds its own."""

    def __reduce__(self):
        return (ProcessLocal, ())
