"""Under-keel clearance inputs per berth (``berth_ukc``; vesselmotion.analysis.ukc).

Revision ID: 0006_ukc
Revises: 0005_resources
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0006_ukc"
down_revision: str | None = "0005_resources"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "berth_ukc",
        sa.Column("berth_id", sa.Integer(), nullable=False),
        sa.Column("depth_to_chart_datum_m", sa.Double(), nullable=False),
        sa.Column("static_draft_m", sa.Double(), nullable=False),
        sa.Column("length_m", sa.Double(), nullable=False),
        sa.Column("beam_m", sa.Double(), nullable=False),
        sa.Column("kg_m", sa.Double(), nullable=True),
        sa.Column("lcg_m", sa.Double(), nullable=False),
        sa.Column("bilge_radius_m", sa.Double(), nullable=False),
        sa.Column("tide_m", sa.Double(), nullable=True),
        sa.Column("tide_levels", sa.JSON(none_as_null=True), nullable=True),
        sa.Column("threshold_m", sa.Double(), nullable=True),
        sa.Column("updated_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(["berth_id"], ["berths.id"], name=op.f("fk_berth_ukc_berth_id_berths"),
                                ondelete="CASCADE"),
        sa.PrimaryKeyConstraint("berth_id", name=op.f("pk_berth_ukc")),
    )


def downgrade() -> None:
    op.drop_table("berth_ukc")
