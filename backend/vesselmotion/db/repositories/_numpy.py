"""Plain SELECTs read straight into numpy (no ORM objects, no per-row Python tuples on PostgreSQL).

On PostgreSQL through psycopg the SELECT runs inside ``COPY (...) TO STDOUT (FORMAT BINARY)``
and, every column being a non-NULL float8 (NULLs are turned into NaN by the query), each
row has the same length, so the whole answer is one ``np.frombuffer`` with a structured
dtype: about 10x faster than fetching tuples. Other databases fetch tuples.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from sqlalchemy.engine import Connection

__all__ = ["float_columns", "nan_if_null", "is_postgres"]

_COPY_HEADER_BYTES = 19  # signature (11) + flags (4) + header extension length (4)
_COPY_TRAILER_BYTES = 2  # int16 -1


def is_postgres(connection: Connection) -> bool:
    """True for PostgreSQL through psycopg 3 (where COPY is available)."""
    return connection.dialect.name == "postgresql" and connection.dialect.driver == "psycopg"


def nan_if_null(connection: Connection, expression: str) -> str:
    """SQL for ``expression`` with NULL read as NaN (only PostgreSQL needs it)."""
    if is_postgres(connection):
        return f"coalesce(({expression})::float8, 'NaN'::float8)"
    return expression


def float_columns(connection: Connection, select_sql: str, params: Sequence[Any],
                  n_columns: int) -> np.ndarray:
    """The rows of ``select_sql`` as a float64 array (n_rows, n_columns).

    Parameters
    ----------
    connection : Connection
        The session's connection (the query joins its transaction).
    select_sql : str
        A SELECT of ``n_columns`` numeric expressions with ``?`` placeholders; on
        PostgreSQL each must be non-NULL (wrap nullable ones in :func:`nan_if_null`).
    params : sequence
        The placeholders' values, in order.
    n_columns : int
    """
    if not is_postgres(connection):
        rows = connection.exec_driver_sql(select_sql, tuple(params)).fetchall()
        # numpy turns None (NULL) into NaN for a float dtype.
        return np.array(rows, dtype=float).reshape(-1, n_columns)
    row_dtype = np.dtype([("n", ">i2")] + [item for i in range(n_columns)
                                           for item in ((f"l{i}", ">i4"), (f"v{i}", ">f8"))])
    buffer = bytearray()
    cursor = connection.connection.driver_connection.cursor()
    try:
        statement = select_sql.replace("?", "%s")
        with cursor.copy(f"COPY ({statement}) TO STDOUT (FORMAT BINARY)", tuple(params)) as copy:
            for chunk in copy:
                buffer += chunk
    finally:
        cursor.close()
    body = memoryview(buffer)[_COPY_HEADER_BYTES:len(buffer) - _COPY_TRAILER_BYTES]
    records = np.frombuffer(body, dtype=row_dtype)
    out = np.empty((records.size, n_columns))
    for i in range(n_columns):
        out[:, i] = records[f"v{i}"]
    return out
