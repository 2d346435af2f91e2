"""The data model (SQLAlchemy 2, typed ``Mapped[]`` columns), one module per aggregate.

Importing this package registers every table on ``Base.metadata``.
"""

from ..base import Base
from .alarms import ALARM_STATES, EVENT_ORIGINS, AlarmEvent
from .samples import BLOCK_LEVELS_S, MotionSample, MotionSampleBlock
from .sites import CALIBRATION_METHODS, Berth, Camera, CameraCalibration, CameraCredential
from .sources import (JOB_STATUSES, RANGE_STATUSES, SOURCE_KINDS, SOURCE_STATUSES, JobRange,
                      ProcessingJob, Source)
from .ukc import BerthUkc
from .users import USER_ROLES, ApiKey, LoginAttempt, User, UserSession
from .vessels import TARGET_KINDS, Target, Vessel
from .webhooks import (DELIVERY_STATUSES, WebhookAllowEntry, WebhookAttempt, WebhookDelivery,
                       WebhookSubscription)

__all__ = [
    "Base", "Berth", "Camera", "CameraCredential", "CameraCalibration", "Vessel", "Target",
    "Source", "ProcessingJob", "JobRange", "MotionSample", "MotionSampleBlock", "AlarmEvent",
    "BLOCK_LEVELS_S", "CALIBRATION_METHODS",
    "WebhookSubscription", "WebhookDelivery", "WebhookAttempt", "WebhookAllowEntry", "User",
    "ApiKey", "UserSession", "LoginAttempt", "SOURCE_KINDS", "SOURCE_STATUSES", "JOB_STATUSES",
    "RANGE_STATUSES", "ALARM_STATES", "EVENT_ORIGINS", "DELIVERY_STATUSES",
    "USER_ROLES", "TARGET_KINDS", "BerthUkc",
]
