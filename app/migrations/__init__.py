"""Alembic migrations of the patient store, applied by :func:`app.store.migrate` at start-up.

A new revision, after changing the tables in ``app/store/tables.py``::

    .venv/bin/alembic -c app/migrations/alembic.ini revision --autogenerate -m "what changed"

(against the database named by ``REHAB_CONSOLE_DATABASE_URL``, or ``rehab-data/rehab.sqlite3``);
read the generated file, then ``tests/app/test_store.py`` checks that the migrated schema
matches the tables.  Never edit a revision that has been released.
"""
