"""Running a study: continuation chains (:mod:`~ernie_rws.studies.execution.continuation`) solved in
parallel into the store (:mod:`~ernie_rws.studies.execution.runner`), on local worker processes or a Dask
cluster (:mod:`~ernie_rws.studies.execution.workers`, :mod:`~ernie_rws.studies.execution.dask_worker`)."""
