"""The motion samples' min/max pyramid (``motion_sample_blocks``), filled from the samples;
where a camera calibration came from (``method``, ``report``).

One row per (source, level, block): rows, measured rows, first/last times, the hull of the
gaps inside the block, and per motion its minimum and maximum with their times, for
blocks of 1 s, 10 s and 100 s (``vesselmotion.db.models.samples.BLOCK_LEVELS_S``). The
samples already stored are summarised here, a source at a time (read in 10,000 s
windows), with the same pure function the writes use
(``vesselmotion.analysis.downsample.summarise_blocks``).

Revision ID: 0005_resources
Revises: 0004_alarms
"""

from collections.abc import Sequence

import numpy as np
import sqlalchemy as sa
from alembic import op

revision: str = "0005_resources"
down_revision: str | None = "0004_alarms"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

_DOFS = ("surge", "sway", "heave", "roll", "pitch", "yaw")
_LEVELS_S = (1.0, 10.0, 100.0)
_GAP_PERIODS = 3.0
_WINDOW_S = 10_000.0  # a multiple of the coarsest block
_BASE = ("n_rows", "n_valid", "t_first_s", "t_last_s", "valid_first_s", "valid_last_s",
         "gap_start_s", "gap_end_s", "gap_longest_s")


def _dof_columns() -> list[sa.Column]:
    return [sa.Column(f"{dof}{suffix}", sa.Double(), nullable=True)
            for dof in _DOFS for suffix in ("_min", "_max", "_t_min_s", "_t_max_s")]


def upgrade() -> None:
    op.create_table(
        "motion_sample_blocks",
        sa.Column("source_id", sa.Integer(), nullable=False),
        sa.Column("level", sa.SmallInteger(), autoincrement=False, nullable=False),
        sa.Column("block", sa.BigInteger(), autoincrement=False, nullable=False),
        sa.Column("n_rows", sa.Integer(), nullable=False),
        sa.Column("n_valid", sa.Integer(), nullable=False),
        sa.Column("t_first_s", sa.Double(), nullable=False),
        sa.Column("t_last_s", sa.Double(), nullable=False),
        sa.Column("valid_first_s", sa.Double(), nullable=True),
        sa.Column("valid_last_s", sa.Double(), nullable=True),
        sa.Column("gap_start_s", sa.Double(), nullable=True),
        sa.Column("gap_end_s", sa.Double(), nullable=True),
        sa.Column("gap_longest_s", sa.Double(), nullable=True),
        *_dof_columns(),
        sa.ForeignKeyConstraint(["source_id"], ["sources.id"],
                                name=op.f("fk_motion_sample_blocks_source_id_sources"),
                                ondelete="CASCADE"),
        sa.PrimaryKeyConstraint("source_id", "level", "block",
                                name=op.f("pk_motion_sample_blocks")),
    )
    _backfill(op.get_bind())
    with op.batch_alter_table("camera_calibrations") as batch:
        batch.add_column(sa.Column("method", sa.String(16), server_default="file",
                                   nullable=False))
        batch.add_column(sa.Column("report", sa.JSON(none_as_null=True), nullable=True))
        batch.create_check_constraint(op.f("ck_camera_calibrations_method"),
                                      "method IN ('file', 'images')")


def downgrade() -> None:
    with op.batch_alter_table("camera_calibrations") as batch:
        batch.drop_constraint(op.f("ck_camera_calibrations_method"), type_="check")
        batch.drop_column("report")
        batch.drop_column("method")
    op.drop_table("motion_sample_blocks")


def _backfill(connection: sa.Connection) -> None:
    from vesselmotion.analysis.downsample import summarise_blocks

    blocks = sa.table("motion_sample_blocks", *[sa.column(c) for c in (
        "source_id", "level", "block", *_BASE,
        *[f"{d}{s}" for d in _DOFS for s in ("_min", "_max", "_t_min_s", "_t_max_s")])])
    sources = connection.execute(sa.text(
        "SELECT s.id, s.fps, min(m.t_s), max(m.t_s) FROM sources s JOIN motion_samples m "
        "ON m.source_id = s.id GROUP BY s.id, s.fps")).all()
    for source_id, fps, t_lo, t_hi in sources:
        period = 1.0 / fps if fps else _median_step(connection, source_id)
        start = np.floor(t_lo / _WINDOW_S) * _WINDOW_S
        while start <= t_hi:
            rows = connection.execute(sa.text(
                f"SELECT t_s, status, {', '.join(_DOFS)} FROM motion_samples "
                "WHERE source_id = :s AND t_s >= :a AND t_s < :b ORDER BY t_s, frame"),
                {"s": source_id, "a": float(start), "b": float(start + _WINDOW_S)}).all()
            start += _WINDOW_S
            if not rows:
                continue
            t = np.array([r[0] for r in rows], dtype=float)
            valid = np.array([r[1] == "ok" for r in rows])
            values = np.array([r[2:] for r in rows], dtype=float)
            records = []
            for level, block_s in enumerate(_LEVELS_S):
                s = summarise_blocks(t, values, valid, block_s, _GAP_PERIODS * period)
                records.extend(_records(source_id, level, s))
            connection.execute(blocks.insert(), records)


def _median_step(connection: sa.Connection, source_id: int) -> float:
    t = np.array(connection.execute(sa.text(
        "SELECT t_s FROM motion_samples WHERE source_id = :s ORDER BY t_s LIMIT 1000"),
        {"s": source_id}).scalars().all(), dtype=float)
    steps = np.diff(t)
    steps = steps[steps > 0]
    return float(np.median(steps)) if steps.size else 1.0


def _records(source_id: int, level: int, s) -> list[dict]:  # noqa: ANN001 - BlockSummary
    def clean(a: np.ndarray) -> list:
        return [None if v != v else v for v in a.tolist()]

    columns = {"block": s.block.tolist(), "n_rows": s.n_rows.tolist(),
               "n_valid": s.n_valid.tolist(), "t_first_s": s.t_first_s.tolist(),
               "t_last_s": s.t_last_s.tolist()}
    for name in _BASE[4:]:
        columns[name] = clean(getattr(s, name))
    for j, dof in enumerate(_DOFS):
        columns[f"{dof}_min"] = clean(s.minimum[:, j])
        columns[f"{dof}_max"] = clean(s.maximum[:, j])
        columns[f"{dof}_t_min_s"] = clean(s.t_min_s[:, j])
        columns[f"{dof}_t_max_s"] = clean(s.t_max_s[:, j])
    names = list(columns)
    return [dict(zip(names, values), source_id=source_id, level=level)
            for values in zip(*columns.values())]
