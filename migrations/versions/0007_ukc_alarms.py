"""Under-keel clearance alarms: ``alarm_events.dof`` may be ``ukc`` (vesselmotion.criteria.ukc).

The UKC alarm's transitions are stored beside the motions' ones, with ``dof`` = ``ukc``
(``statistic`` = ``minimum``; value, threshold and criterion in prototype metres). Only the
CHECK on ``dof`` changes (SQLite rebuilds the table in a batch).

Downgrade **deletes the UKC events** (the old CHECK admits none); their webhook deliveries
stay, unlinked (``alarm_event_id`` is set NULL by its foreign key).

Revision ID: 0007_ukc_alarms
Revises: 0006_ukc
"""

from collections.abc import Sequence

from alembic import op

revision: str = "0007_ukc_alarms"
down_revision: str | None = "0006_ukc"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

_DOFS = "'surge', 'sway', 'heave', 'roll', 'pitch', 'yaw'"


def _replace_dof_check(allowed: str) -> None:
    with op.batch_alter_table("alarm_events") as batch:
        batch.drop_constraint(op.f("ck_alarm_events_dof"), type_="check")
        batch.create_check_constraint(op.f("ck_alarm_events_dof"), f"dof IN ({allowed})")


def upgrade() -> None:
    _replace_dof_check(f"{_DOFS}, 'ukc'")


def downgrade() -> None:
    op.execute("UPDATE webhook_deliveries SET alarm_event_id = NULL WHERE alarm_event_id IN "
               "(SELECT id FROM alarm_events WHERE dof = 'ukc')")
    op.execute("DELETE FROM alarm_events WHERE dof = 'ukc'")
    _replace_dof_check(_DOFS)
