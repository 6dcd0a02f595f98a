"""The paper's design studies (sec. 5) and what-if runs, on the fast linear path, one module per study.

Every study has the same call shape (as SALib's sample/analyze functions do)::

    result = <study>.run(model, *, store=None, workers=1, scheduler=None, progress=True, ...)
    result.table()   # fixed-width text
    result.plot()    # a matplotlib Figure (drawn by ``figures``; computing never draws)
    result.to_dict() # JSON-ready; result.rows() the CSV table

``store`` (a :class:`~suv_mj.studies.store.Store` or a path) keeps each evaluated design as it completes, so an
interrupted study resumes with nothing lost or repeated; ``workers`` runs a local process pool and
``scheduler`` an existing Dask distributed cluster (see :mod:`~suv_mj.studies.runner`).

Every result keeps the contract of :mod:`suv_mj.util.results`: ``to_dict()``, ``table()``, ``plot(ax=None)`` and
``save(folder)`` (the run folder's files of ``suv-mj study``).

Modules: ``whatif`` (one variant) and ``whatif_batch`` (``--cases``, read by ``cases``), ``added_mass`` (Fig. 18),
``parametric`` (Fig. 19), ``doe`` (L27 + 3^8, ANOVA, Fig. 20), ``sensitivity`` (ANOVA ranking + Sobol), ``optimize``
(Tables 4, 5, Fig. 21), ``paths`` (transfer paths), ``robust`` (the optimum over an idle-speed band), ``guide`` (the
design guide); ``design``, ``sizes`` (each method's limits and the bounds on designs and workers), ``store``,
``runner``, ``cluster`` (a Dask scheduler reached with bounded waits), ``anova``, ``arrays``, ``figures`` support them;
``objectives`` (what a study minimises: the seat level, an order's level, the ISO 2631-1 weighted r.m.s.) and
``time_kernel`` (designs in MuJoCo's time domain, batched rollouts) are issue 34's.
"""

from ..util.errors import SuvMjError

__all__ = [
    "added_mass",
    "anova",
    "arrays",
    "cases",
    "cluster",
    "design",
    "doe",
    "figures",
    "guide",
    "objectives",
    "optimize",
    "parametric",
    "paths",
    "robust",
    "runner",
    "sensitivity",
    "sizes",
    "store",
    "time_kernel",
    "whatif",
    "whatif_batch",
    "StudyError",
]


class StudyError(SuvMjError, ValueError):
    """A study that cannot run as asked (bad cases file, unreachable scheduler, ...); one-line message."""
