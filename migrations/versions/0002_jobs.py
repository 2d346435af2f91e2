"""Processing jobs keep what they run with (config) and their reference pose.

Revision ID: 0002_jobs
Revises: 0001
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0002_jobs"
down_revision: str | None = "0001"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    # Batch mode: SQLite rebuilds the table; PostgreSQL gets plain ALTER TABLE statements.
    with op.batch_alter_table("processing_jobs") as batch:
        batch.add_column(sa.Column("config", sa.JSON(none_as_null=True), nullable=True))
        batch.add_column(sa.Column("reference", sa.JSON(none_as_null=True), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("processing_jobs") as batch:
        batch.drop_column("reference")
        batch.drop_column("config")
