"""Alarms wired to the berths: no_data events, the berth's alarm settings, webhook claims,
attempts and the SSRF allow-list.

- ``alarm_events``: state ``no_data``; ``value``/``threshold`` nullable (no_data has none);
  ``origin`` (live | recording), ``statistic``, ``criterion``, ``window_s`` (prototype s),
  ``t_s`` (the source's clock), ``ack_by``; one event per (source, dof, t_s);
  ``rule_id`` goes with ``alarm_rules``: a berth's criteria are its preset, overrides and
  ``berths.alarm_settings`` (never used: the table held no rule anywhere).
- ``webhook_deliveries``: ``status`` with a claim (``lease_owner``, ``lease_expires_at``),
  ``schedule_base`` (manual redelivery starts a new round), ``last_attempt_at``,
  ``alarm_event_id``; ``webhook_attempts`` (the delivery log); ``webhook_allowlist``.

Revision ID: 0004_alarms
Revises: 0003_auth
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0004_alarms"
down_revision: str | None = "0003_auth"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

_DOFS = "'surge', 'sway', 'heave', 'roll', 'pitch', 'yaw'"
_NEW_STATES = "'no_data', 'normal', 'warning', 'alarm'"
_OLD_STATES = "'normal', 'warning', 'alarm'"
_BigId = sa.BigInteger().with_variant(sa.Integer(), "sqlite")


def _epoch(column: str) -> str:
    if op.get_bind().dialect.name == "sqlite":
        return f"CAST(strftime('%s', {column}) AS REAL)"
    return f"EXTRACT(EPOCH FROM {column})"


def _upgrade_alarm_events() -> None:
    with op.batch_alter_table("alarm_events") as batch:
        batch.drop_constraint("fk_alarm_events_rule_id_alarm_rules", type_="foreignkey")
        batch.drop_index("ix_alarm_events_rule_id")
        batch.drop_column("rule_id")
        batch.drop_constraint(op.f("ck_alarm_events_from_state"), type_="check")
        batch.drop_constraint(op.f("ck_alarm_events_to_state"), type_="check")
        batch.alter_column("value", existing_type=sa.Double(), nullable=True)
        batch.alter_column("threshold", existing_type=sa.Double(), nullable=True)
        for name, kind in (("origin", sa.String(16)), ("statistic", sa.String(32)),
                           ("criterion", sa.Double()), ("window_s", sa.Double()),
                           ("t_s", sa.Double())):
            batch.add_column(sa.Column(name, kind, nullable=True))
        batch.add_column(sa.Column("ack_by", sa.String(320), nullable=True))
    # Rows from before (there were none: nothing wrote alarm events) become live
    # peak-to-peak events with a 10-minute window, their threshold as the criterion.
    op.execute("UPDATE alarm_events SET origin = 'live', statistic = 'peak_to_peak', "
               f"criterion = threshold, window_s = 600, t_s = {_epoch('at')}")
    with op.batch_alter_table("alarm_events") as batch:
        for name, kind in (("origin", sa.String(16)), ("statistic", sa.String(32)),
                           ("criterion", sa.Double()), ("window_s", sa.Double()),
                           ("t_s", sa.Double())):
            batch.alter_column(name, existing_type=kind, nullable=False)
        for column in ("from_state", "to_state"):
            batch.create_check_constraint(op.f(f"ck_alarm_events_{column}"),
                                          f"{column} IN ({_NEW_STATES})")
        batch.create_check_constraint(op.f("ck_alarm_events_origin"),
                                      "origin IN ('live', 'recording')")
        batch.create_unique_constraint("uq_alarm_events_source_id_dof_t_s",
                                       ["source_id", "dof", "t_s"])


def _upgrade_deliveries() -> None:
    with op.batch_alter_table("webhook_deliveries") as batch:
        batch.add_column(sa.Column("alarm_event_id", _BigId, nullable=True))
        batch.add_column(sa.Column("status", sa.String(16), server_default="pending",
                                   nullable=False))
        batch.add_column(sa.Column("schedule_base", sa.Integer(), server_default="0",
                                   nullable=False))
        batch.add_column(sa.Column("last_attempt_at", sa.DateTime(timezone=True), nullable=True))
        batch.add_column(sa.Column("lease_owner", sa.String(200), nullable=True))
        batch.add_column(sa.Column("lease_expires_at", sa.DateTime(timezone=True), nullable=True))
        batch.create_foreign_key("fk_webhook_deliveries_alarm_event_id_alarm_events",
                                 "alarm_events", ["alarm_event_id"], ["id"], ondelete="SET NULL")
        batch.create_index("ix_webhook_deliveries_alarm_event_id", ["alarm_event_id"])
        batch.create_check_constraint(
            op.f("ck_webhook_deliveries_status"),
            "status IN ('pending', 'sending', 'delivered', 'failed')")
    op.execute("UPDATE webhook_deliveries SET status = 'delivered' WHERE delivered_at IS NOT NULL")
    op.execute("UPDATE webhook_deliveries SET status = 'failed' "
               "WHERE delivered_at IS NULL AND next_attempt_at IS NULL")


def _create_tables() -> None:
    op.create_table(
        "webhook_attempts",
        sa.Column("id", _BigId, autoincrement=True, nullable=False),
        sa.Column("delivery_id", _BigId, nullable=False),
        sa.Column("attempt_no", sa.Integer(), nullable=False),
        sa.Column("worker", sa.String(200), nullable=True),
        sa.Column("started_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("finished_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("outcome", sa.String(16), nullable=True),
        sa.Column("status_code", sa.Integer(), nullable=True),
        sa.Column("error", sa.Text(), nullable=True),
        sa.Column("duration_s", sa.Double(), nullable=True),
        sa.Column("response_excerpt", sa.Text(), nullable=True),
        sa.CheckConstraint("outcome IN ('delivered', 'retry', 'failed', 'disabled', "
                           "'interrupted')", name=op.f("ck_webhook_attempts_outcome")),
        sa.ForeignKeyConstraint(["delivery_id"], ["webhook_deliveries.id"],
                                name="fk_webhook_attempts_delivery_id_webhook_deliveries",
                                ondelete="CASCADE"),
        sa.PrimaryKeyConstraint("id", name="pk_webhook_attempts"),
        sa.UniqueConstraint("delivery_id", "attempt_no",
                            name="uq_webhook_attempts_delivery_id_attempt_no"),
    )
    op.create_table(
        "webhook_allowlist",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("entry", sa.String(255), nullable=False),
        sa.Column("note", sa.Text(), nullable=True),
        sa.Column("created_by", sa.Integer(), nullable=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(["created_by"], ["users.id"],
                                name="fk_webhook_allowlist_created_by_users", ondelete="SET NULL"),
        sa.PrimaryKeyConstraint("id", name="pk_webhook_allowlist"),
        sa.UniqueConstraint("entry", name="uq_webhook_allowlist_entry"),
    )


def upgrade() -> None:
    _upgrade_alarm_events()
    op.drop_index("ix_alarm_rules_berth_id", table_name="alarm_rules")
    op.drop_table("alarm_rules")
    with op.batch_alter_table("berths") as batch:
        batch.add_column(sa.Column("alarm_settings", sa.JSON(none_as_null=True), nullable=True))
    with op.batch_alter_table("webhook_subscriptions") as batch:
        batch.add_column(sa.Column("disabled_reason", sa.Text(), nullable=True))
    _upgrade_deliveries()
    _create_tables()


def _downgrade_alarm_events() -> None:
    # The old schema cannot hold no_data events nor events without a value: they go.
    op.execute("DELETE FROM alarm_events WHERE from_state = 'no_data' OR to_state = 'no_data' "
               "OR value IS NULL OR threshold IS NULL")
    with op.batch_alter_table("alarm_events") as batch:
        batch.drop_constraint("uq_alarm_events_source_id_dof_t_s", type_="unique")
        batch.drop_constraint(op.f("ck_alarm_events_origin"), type_="check")
        batch.drop_constraint(op.f("ck_alarm_events_from_state"), type_="check")
        batch.drop_constraint(op.f("ck_alarm_events_to_state"), type_="check")
        for name in ("ack_by", "t_s", "window_s", "criterion", "statistic", "origin"):
            batch.drop_column(name)
        batch.alter_column("value", existing_type=sa.Double(), nullable=False)
        batch.alter_column("threshold", existing_type=sa.Double(), nullable=False)
        for column in ("from_state", "to_state"):
            batch.create_check_constraint(op.f(f"ck_alarm_events_{column}"),
                                          f"{column} IN ({_OLD_STATES})")
        batch.add_column(sa.Column("rule_id", sa.Integer(), nullable=True))
        batch.create_foreign_key("fk_alarm_events_rule_id_alarm_rules", "alarm_rules",
                                 ["rule_id"], ["id"], ondelete="SET NULL")
        batch.create_index("ix_alarm_events_rule_id", ["rule_id"])


def _create_alarm_rules() -> None:
    op.create_table(
        "alarm_rules",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("berth_id", sa.Integer(), nullable=False),
        sa.Column("name", sa.String(length=200), nullable=True),
        sa.Column("dof", sa.String(length=8), nullable=False),
        sa.Column("statistic", sa.String(length=32), nullable=False),
        sa.Column("window_s", sa.Double(), nullable=False),
        sa.Column("threshold", sa.Double(), nullable=False),
        sa.Column("warning_fraction", sa.Double(), nullable=False),
        sa.Column("enabled", sa.Boolean(), server_default=sa.true(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.CheckConstraint(f"dof IN ({_DOFS})", name=op.f("ck_alarm_rules_dof")),
        sa.ForeignKeyConstraint(["berth_id"], ["berths.id"], name="fk_alarm_rules_berth_id_berths",
                                ondelete="CASCADE"),
        sa.PrimaryKeyConstraint("id", name="pk_alarm_rules"),
    )
    op.create_index("ix_alarm_rules_berth_id", "alarm_rules", ["berth_id"], unique=False)


def downgrade() -> None:
    op.drop_table("webhook_allowlist")
    op.drop_table("webhook_attempts")
    with op.batch_alter_table("webhook_deliveries") as batch:
        batch.drop_constraint(op.f("ck_webhook_deliveries_status"), type_="check")
        batch.drop_index("ix_webhook_deliveries_alarm_event_id")
        batch.drop_constraint("fk_webhook_deliveries_alarm_event_id_alarm_events",
                              type_="foreignkey")
        for name in ("lease_expires_at", "lease_owner", "last_attempt_at", "schedule_base",
                     "status", "alarm_event_id"):
            batch.drop_column(name)
    with op.batch_alter_table("webhook_subscriptions") as batch:
        batch.drop_column("disabled_reason")
    with op.batch_alter_table("berths") as batch:
        batch.drop_column("alarm_settings")
    _create_alarm_rules()
    _downgrade_alarm_events()
