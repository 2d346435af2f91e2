"""The data model (SQLAlchemy 2, typed ``Mapped[]`` columns), one module per aggregate.

Importing this package registers every table on ``Base.metadata``.
"""

from ..base import Base
from .alarms import ALARM_STATES, AlarmEvent, AlarmRule
from .samples import MotionSample
from .sites import Berth, Camera, CameraCalibration, CameraCredential
from .sources import (JOB_STATUSES, RANGE_STATUSES, SOURCE_KINDS, SOURCE_STATUSES, JobRange,
                      ProcessingJob, Source)
from .users import USER_ROLES, ApiKey, LoginAttempt, User, UserSession
from .vessels import TARGET_KINDS, Target, Vessel
from .webhooks import WebhookDelivery, WebhookSubscription

__all__ = [
    "Base", "Berth", "Camera", "CameraCredential", "CameraCalibration", "Vessel", "Target",
    "Source", "ProcessingJob", "JobRange", "MotionSample", "AlarmRule", "AlarmEvent",
    "WebhookSubscription", "WebhookDelivery", "User", "ApiKey", "UserSession", "LoginAttempt",
    "SOURCE_KINDS", "SOURCE_STATUSES", "JOB_STATUSES", "RANGE_STATUSES", "ALARM_STATES",
    "USER_ROLES", "TARGET_KINDS",
]
