"""Initial schema: every table of vesselmotion.db.models, identical on SQLite and PostgreSQL.

Revision ID: 0001
Revises: (none)
Create Date: 2026-12-14 22:58:28.345247
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op


revision: str = '0001'
down_revision: str | None = None
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table('berths',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('name', sa.String(length=200), nullable=False),
    sa.Column('description', sa.Text(), nullable=True),
    sa.Column('criteria_preset', sa.String(length=100), nullable=True),
    sa.Column('criteria_overrides', sa.JSON(), nullable=False),
    sa.Column('water_depth_m', sa.Double(), nullable=True),
    sa.Column('quay_heading_deg', sa.Double(), nullable=True),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_berths')),
    sa.UniqueConstraint('name', name=op.f('uq_berths_name'))
    )
    op.create_table('users',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('email', sa.String(length=320), nullable=False),
    sa.Column('password_hash', sa.String(length=500), nullable=False),
    sa.Column('role', sa.String(length=16), nullable=False),
    sa.Column('active', sa.Boolean(), server_default=sa.true(), nullable=False),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.CheckConstraint("role IN ('viewer', 'operator', 'admin')", name=op.f('ck_users_role')),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_users')),
    sa.UniqueConstraint('email', name=op.f('uq_users_email'))
    )
    op.create_table('vessels',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('name', sa.String(length=200), nullable=False),
    sa.Column('scale', sa.Double(), nullable=False),
    sa.Column('vessel_json', sa.JSON(), nullable=False),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_vessels')),
    sa.UniqueConstraint('name', name=op.f('uq_vessels_name'))
    )
    op.create_table('alarm_rules',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('berth_id', sa.Integer(), nullable=False),
    sa.Column('name', sa.String(length=200), nullable=True),
    sa.Column('dof', sa.String(length=8), nullable=False),
    sa.Column('statistic', sa.String(length=32), nullable=False),
    sa.Column('window_s', sa.Double(), nullable=False),
    sa.Column('threshold', sa.Double(), nullable=False),
    sa.Column('warning_fraction', sa.Double(), nullable=False),
    sa.Column('enabled', sa.Boolean(), server_default=sa.true(), nullable=False),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.CheckConstraint("dof IN ('surge', 'sway', 'heave', 'roll', 'pitch', 'yaw')", name=op.f('ck_alarm_rules_dof')),
    sa.ForeignKeyConstraint(['berth_id'], ['berths.id'], name=op.f('fk_alarm_rules_berth_id_berths'), ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_alarm_rules'))
    )
    op.create_index(op.f('ix_alarm_rules_berth_id'), 'alarm_rules', ['berth_id'], unique=False)
    op.create_table('api_keys',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('user_id', sa.Integer(), nullable=False),
    sa.Column('name', sa.String(length=200), nullable=True),
    sa.Column('prefix', sa.String(length=32), nullable=False),
    sa.Column('key_hash', sa.String(length=500), nullable=False),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.Column('last_used_at', sa.DateTime(timezone=True), nullable=True),
    sa.Column('revoked_at', sa.DateTime(timezone=True), nullable=True),
    sa.ForeignKeyConstraint(['user_id'], ['users.id'], name=op.f('fk_api_keys_user_id_users'), ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_api_keys')),
    sa.UniqueConstraint('prefix', name=op.f('uq_api_keys_prefix'))
    )
    op.create_index(op.f('ix_api_keys_user_id'), 'api_keys', ['user_id'], unique=False)
    op.create_table('cameras',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('berth_id', sa.Integer(), nullable=False),
    sa.Column('name', sa.String(length=200), nullable=False),
    sa.Column('stream_url', sa.Text(), nullable=True),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.ForeignKeyConstraint(['berth_id'], ['berths.id'], name=op.f('fk_cameras_berth_id_berths'), ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_cameras')),
    sa.UniqueConstraint('berth_id', 'name', name=op.f('uq_cameras_berth_id_name'))
    )
    op.create_index(op.f('ix_cameras_berth_id'), 'cameras', ['berth_id'], unique=False)
    op.create_table('targets',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('vessel_id', sa.Integer(), nullable=False),
    sa.Column('name', sa.String(length=200), nullable=False),
    sa.Column('kind', sa.String(length=16), nullable=False),
    sa.Column('points', sa.JSON(), nullable=False),
    sa.CheckConstraint("kind IN ('cuboid', 'points', 'aruco')", name=op.f('ck_targets_kind')),
    sa.ForeignKeyConstraint(['vessel_id'], ['vessels.id'], name=op.f('fk_targets_vessel_id_vessels'), ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_targets')),
    sa.UniqueConstraint('vessel_id', 'name', name=op.f('uq_targets_vessel_id_name'))
    )
    op.create_index(op.f('ix_targets_vessel_id'), 'targets', ['vessel_id'], unique=False)
    op.create_table('webhook_subscriptions',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('berth_id', sa.Integer(), nullable=True),
    sa.Column('url', sa.Text(), nullable=False),
    sa.Column('secret', sa.String(length=200), nullable=False),
    sa.Column('event_types', sa.JSON(), nullable=False),
    sa.Column('description', sa.Text(), nullable=True),
    sa.Column('active', sa.Boolean(), server_default=sa.true(), nullable=False),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.ForeignKeyConstraint(['berth_id'], ['berths.id'], name=op.f('fk_webhook_subscriptions_berth_id_berths'), ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_webhook_subscriptions'))
    )
    op.create_index(op.f('ix_webhook_subscriptions_berth_id'), 'webhook_subscriptions', ['berth_id'], unique=False)
    op.create_table('camera_calibrations',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('camera_id', sa.Integer(), nullable=False),
    sa.Column('camera_json', sa.JSON(), nullable=False),
    sa.Column('rms_px', sa.Double(), nullable=True),
    sa.Column('active', sa.Boolean(), server_default=sa.false(), nullable=False),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.ForeignKeyConstraint(['camera_id'], ['cameras.id'], name=op.f('fk_camera_calibrations_camera_id_cameras'), ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_camera_calibrations'))
    )
    op.create_index('ix_camera_calibrations_camera_id', 'camera_calibrations', ['camera_id'], unique=False)
    op.create_index('uq_camera_calibrations_active', 'camera_calibrations', ['camera_id'], unique=True, sqlite_where=sa.text('active'), postgresql_where=sa.text('active'))
    op.create_table('camera_credentials',
    sa.Column('camera_id', sa.Integer(), nullable=False),
    sa.Column('username', sa.String(length=200), nullable=True),
    sa.Column('password', sa.String(length=500), nullable=True),
    sa.Column('updated_at', sa.DateTime(timezone=True), nullable=False),
    sa.ForeignKeyConstraint(['camera_id'], ['cameras.id'], name=op.f('fk_camera_credentials_camera_id_cameras'), ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('camera_id', name=op.f('pk_camera_credentials'))
    )
    op.create_table('sources',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('kind', sa.String(length=16), nullable=False),
    sa.Column('name', sa.String(length=200), nullable=True),
    sa.Column('berth_id', sa.Integer(), nullable=False),
    sa.Column('camera_id', sa.Integer(), nullable=False),
    sa.Column('vessel_id', sa.Integer(), nullable=False),
    sa.Column('uri', sa.Text(), nullable=False),
    sa.Column('seed', sa.JSON(), nullable=True),
    sa.Column('status', sa.String(length=16), nullable=False),
    sa.Column('fps', sa.Double(), nullable=True),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.CheckConstraint("kind IN ('recording', 'stream')", name=op.f('ck_sources_kind')),
    sa.CheckConstraint("status IN ('new', 'processing', 'ready', 'failed', 'live', 'stopped')", name=op.f('ck_sources_status')),
    sa.ForeignKeyConstraint(['berth_id'], ['berths.id'], name=op.f('fk_sources_berth_id_berths'), ondelete='RESTRICT'),
    sa.ForeignKeyConstraint(['camera_id'], ['cameras.id'], name=op.f('fk_sources_camera_id_cameras'), ondelete='RESTRICT'),
    sa.ForeignKeyConstraint(['vessel_id'], ['vessels.id'], name=op.f('fk_sources_vessel_id_vessels'), ondelete='RESTRICT'),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_sources'))
    )
    op.create_index(op.f('ix_sources_berth_id'), 'sources', ['berth_id'], unique=False)
    op.create_index(op.f('ix_sources_camera_id'), 'sources', ['camera_id'], unique=False)
    op.create_index(op.f('ix_sources_vessel_id'), 'sources', ['vessel_id'], unique=False)
    op.create_table('webhook_deliveries',
    sa.Column('id', sa.BigInteger().with_variant(sa.Integer(), 'sqlite'), autoincrement=True, nullable=False),
    sa.Column('subscription_id', sa.Integer(), nullable=False),
    sa.Column('event_id', sa.String(length=64), nullable=False),
    sa.Column('event_type', sa.String(length=64), nullable=False),
    sa.Column('payload', sa.JSON(), nullable=False),
    sa.Column('attempt', sa.Integer(), server_default='0', nullable=False),
    sa.Column('status_code', sa.Integer(), nullable=True),
    sa.Column('error', sa.Text(), nullable=True),
    sa.Column('next_attempt_at', sa.DateTime(timezone=True), nullable=True),
    sa.Column('delivered_at', sa.DateTime(timezone=True), nullable=True),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.ForeignKeyConstraint(['subscription_id'], ['webhook_subscriptions.id'], name=op.f('fk_webhook_deliveries_subscription_id_webhook_subscriptions'), ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_webhook_deliveries')),
    sa.UniqueConstraint('subscription_id', 'event_id', name=op.f('uq_webhook_deliveries_subscription_id_event_id'))
    )
    op.create_index('ix_webhook_deliveries_next_attempt_at', 'webhook_deliveries', ['next_attempt_at'], unique=False)
    op.create_table('alarm_events',
    sa.Column('id', sa.BigInteger().with_variant(sa.Integer(), 'sqlite'), autoincrement=True, nullable=False),
    sa.Column('berth_id', sa.Integer(), nullable=False),
    sa.Column('rule_id', sa.Integer(), nullable=True),
    sa.Column('source_id', sa.Integer(), nullable=True),
    sa.Column('dof', sa.String(length=8), nullable=False),
    sa.Column('from_state', sa.String(length=16), nullable=False),
    sa.Column('to_state', sa.String(length=16), nullable=False),
    sa.Column('value', sa.Double(), nullable=False),
    sa.Column('threshold', sa.Double(), nullable=False),
    sa.Column('at', sa.DateTime(timezone=True), nullable=False),
    sa.Column('acknowledged_by', sa.Integer(), nullable=True),
    sa.Column('ack_note', sa.Text(), nullable=True),
    sa.Column('ack_at', sa.DateTime(timezone=True), nullable=True),
    sa.CheckConstraint("dof IN ('surge', 'sway', 'heave', 'roll', 'pitch', 'yaw')", name=op.f('ck_alarm_events_dof')),
    sa.CheckConstraint("from_state IN ('normal', 'warning', 'alarm')", name=op.f('ck_alarm_events_from_state')),
    sa.CheckConstraint("to_state IN ('normal', 'warning', 'alarm')", name=op.f('ck_alarm_events_to_state')),
    sa.ForeignKeyConstraint(['acknowledged_by'], ['users.id'], name=op.f('fk_alarm_events_acknowledged_by_users'), ondelete='SET NULL'),
    sa.ForeignKeyConstraint(['berth_id'], ['berths.id'], name=op.f('fk_alarm_events_berth_id_berths'), ondelete='CASCADE'),
    sa.ForeignKeyConstraint(['rule_id'], ['alarm_rules.id'], name=op.f('fk_alarm_events_rule_id_alarm_rules'), ondelete='SET NULL'),
    sa.ForeignKeyConstraint(['source_id'], ['sources.id'], name=op.f('fk_alarm_events_source_id_sources'), ondelete='SET NULL'),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_alarm_events'))
    )
    op.create_index(op.f('ix_alarm_events_acknowledged_by'), 'alarm_events', ['acknowledged_by'], unique=False)
    op.create_index('ix_alarm_events_berth_id_at', 'alarm_events', ['berth_id', 'at'], unique=False)
    op.create_index(op.f('ix_alarm_events_rule_id'), 'alarm_events', ['rule_id'], unique=False)
    op.create_index(op.f('ix_alarm_events_source_id'), 'alarm_events', ['source_id'], unique=False)
    op.create_table('motion_samples',
    sa.Column('id', sa.BigInteger().with_variant(sa.Integer(), 'sqlite'), autoincrement=True, nullable=False),
    sa.Column('source_id', sa.Integer(), nullable=False),
    sa.Column('frame', sa.Integer(), nullable=False),
    sa.Column('t_s', sa.Double(), nullable=False),
    sa.Column('surge', sa.Double(), nullable=True),
    sa.Column('sway', sa.Double(), nullable=True),
    sa.Column('heave', sa.Double(), nullable=True),
    sa.Column('roll', sa.Double(), nullable=True),
    sa.Column('pitch', sa.Double(), nullable=True),
    sa.Column('yaw', sa.Double(), nullable=True),
    sa.Column('rms_px', sa.Double(), nullable=True),
    sa.Column('n_points', sa.Integer(), server_default='0', nullable=False),
    sa.Column('status', sa.String(length=32), nullable=False),
    sa.ForeignKeyConstraint(['source_id'], ['sources.id'], name=op.f('fk_motion_samples_source_id_sources'), ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_motion_samples')),
    sa.UniqueConstraint('source_id', 'frame', name=op.f('uq_motion_samples_source_id_frame'))
    )
    op.create_index('ix_motion_samples_source_id_t_s', 'motion_samples', ['source_id', 't_s'], unique=False)
    op.create_table('processing_jobs',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('source_id', sa.Integer(), nullable=False),
    sa.Column('status', sa.String(length=16), nullable=False),
    sa.Column('frames_total', sa.Integer(), nullable=True),
    sa.Column('frames_done', sa.Integer(), server_default='0', nullable=False),
    sa.Column('frames_lost', sa.Integer(), server_default='0', nullable=False),
    sa.Column('fps', sa.Double(), nullable=True),
    sa.Column('error', sa.Text(), nullable=True),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.Column('started_at', sa.DateTime(timezone=True), nullable=True),
    sa.Column('finished_at', sa.DateTime(timezone=True), nullable=True),
    sa.Column('updated_at', sa.DateTime(timezone=True), nullable=False),
    sa.CheckConstraint("status IN ('queued', 'running', 'done', 'failed', 'cancelled')", name=op.f('ck_processing_jobs_status')),
    sa.ForeignKeyConstraint(['source_id'], ['sources.id'], name=op.f('fk_processing_jobs_source_id_sources'), ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_processing_jobs'))
    )
    op.create_index(op.f('ix_processing_jobs_source_id'), 'processing_jobs', ['source_id'], unique=False)
    op.create_index(op.f('ix_processing_jobs_status'), 'processing_jobs', ['status'], unique=False)
    op.create_table('job_ranges',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('job_id', sa.Integer(), nullable=False),
    sa.Column('start_frame', sa.Integer(), nullable=False),
    sa.Column('end_frame', sa.Integer(), nullable=False),
    sa.Column('status', sa.String(length=16), nullable=False),
    sa.Column('lease_owner', sa.String(length=200), nullable=True),
    sa.Column('lease_expires_at', sa.DateTime(timezone=True), nullable=True),
    sa.Column('attempts', sa.Integer(), server_default='0', nullable=False),
    sa.CheckConstraint("status IN ('pending', 'leased', 'done', 'failed')", name=op.f('ck_job_ranges_status')),
    sa.CheckConstraint('start_frame < end_frame', name=op.f('ck_job_ranges_frames_ordered')),
    sa.ForeignKeyConstraint(['job_id'], ['processing_jobs.id'], name=op.f('fk_job_ranges_job_id_processing_jobs'), ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_job_ranges')),
    sa.UniqueConstraint('job_id', 'start_frame', name=op.f('uq_job_ranges_job_id_start_frame'))
    )


def downgrade() -> None:
    op.drop_table('job_ranges')
    op.drop_index(op.f('ix_processing_jobs_status'), table_name='processing_jobs')
    op.drop_index(op.f('ix_processing_jobs_source_id'), table_name='processing_jobs')
    op.drop_table('processing_jobs')
    op.drop_index('ix_motion_samples_source_id_t_s', table_name='motion_samples')
    op.drop_table('motion_samples')
    op.drop_index(op.f('ix_alarm_events_source_id'), table_name='alarm_events')
    op.drop_index(op.f('ix_alarm_events_rule_id'), table_name='alarm_events')
    op.drop_index('ix_alarm_events_berth_id_at', table_name='alarm_events')
    op.drop_index(op.f('ix_alarm_events_acknowledged_by'), table_name='alarm_events')
    op.drop_table('alarm_events')
    op.drop_index('ix_webhook_deliveries_next_attempt_at', table_name='webhook_deliveries')
    op.drop_table('webhook_deliveries')
    op.drop_index(op.f('ix_sources_vessel_id'), table_name='sources')
    op.drop_index(op.f('ix_sources_camera_id'), table_name='sources')
    op.drop_index(op.f('ix_sources_berth_id'), table_name='sources')
    op.drop_table('sources')
    op.drop_table('camera_credentials')
    op.drop_index('uq_camera_calibrations_active', table_name='camera_calibrations', sqlite_where=sa.text('active'), postgresql_where=sa.text('active'))
    op.drop_index('ix_camera_calibrations_camera_id', table_name='camera_calibrations')
    op.drop_table('camera_calibrations')
    op.drop_index(op.f('ix_webhook_subscriptions_berth_id'), table_name='webhook_subscriptions')
    op.drop_table('webhook_subscriptions')
    op.drop_index(op.f('ix_targets_vessel_id'), table_name='targets')
    op.drop_table('targets')
    op.drop_index(op.f('ix_cameras_berth_id'), table_name='cameras')
    op.drop_table('cameras')
    op.drop_index(op.f('ix_api_keys_user_id'), table_name='api_keys')
    op.drop_table('api_keys')
    op.drop_index(op.f('ix_alarm_rules_berth_id'), table_name='alarm_rules')
    op.drop_table('alarm_rules')
    op.drop_table('vessels')
    op.drop_table('users')
    op.drop_table('berths')
