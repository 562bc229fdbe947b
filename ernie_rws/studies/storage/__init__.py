"""A study's storage: the results store (:mod:`~ernie_rws.studies.storage.store`), its files and records
(:mod:`~ernie_rws.studies.storage.records`), their integrity (:mod:`~ernie_rws.studies.storage.integrity`),
and a study read back from it (:mod:`~ernie_rws.studies.storage.readback`)."""
