"""The studies' reports, written from a results store: ``report.md`` and its sections
(:mod:`~ernie_rws.studies.reporting.report`), the paper's claims beside the store's
(:mod:`~ernie_rws.studies.reporting.claims`), the findings (:mod:`~ernie_rws.studies.reporting.findings`), the
figures (:mod:`~ernie_rws.studies.reporting.figures`) and the markdown they share
(:mod:`~ernie_rws.studies.reporting.markdown`)."""
