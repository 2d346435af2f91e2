"""Migration 0007: ``alarm_events.dof`` admits ``ukc`` after it, not before; the way down
removes the UKC events and keeps the motions' ones. On SQLite and PostgreSQL."""

from __future__ import annotations

from datetime import UTC, datetime

import pytest
from sqlalchemy import insert, select
from sqlalchemy.exc import IntegrityError

from vesselmotion.db import migrate
from vesselmotion.db.models import AlarmEvent
from vesselmotion.db.repositories import berths
from vesselmotion.db.session import make_engine, session_factory, session_scope


def _event(berth_id: int, dof: str, t_s: float) -> dict:
    return {"berth_id": berth_id, "origin": "live", "dof": dof, "from_state": "normal",
            "to_state": "alarm", "statistic": "minimum" if dof == "ukc" else "peak_to_peak",
            "value": 0.9, "threshold": 1.0, "criterion": 1.0, "window_s": 60.0, "t_s": t_s,
            "at": datetime.fromtimestamp(t_s, UTC)}


def _dofs(engine) -> list[str]:  # noqa: ANN001
    with engine.connect() as connection:
        return sorted(connection.scalars(select(AlarmEvent.__table__.c.dof)))


def test_ukc_events_are_admitted_from_0007_and_removed_on_the_way_down(db_url: str) -> None:
    migrate.upgrade(db_url, "0006_ukc")
    engine = make_engine(db_url)
    try:
        with session_scope(session_factory(engine)) as s:
            berth_id = berths.create_berth(s, "Quay 1").id
        table = AlarmEvent.__table__
        with pytest.raises(IntegrityError, match="ck_alarm_events_dof|CHECK"):
            with engine.begin() as connection:
                connection.execute(insert(table).values(**_event(berth_id, "ukc", 1.0)))
        with engine.begin() as connection:
            connection.execute(insert(table).values(**_event(berth_id, "heave", 1.0)))

        migrate.upgrade(db_url)
        with engine.begin() as connection:
            connection.execute(insert(table).values(**_event(berth_id, "ukc", 2.0)))
        assert _dofs(engine) == ["heave", "ukc"]
        with pytest.raises(IntegrityError, match="ck_alarm_events_dof|CHECK"):
            with engine.begin() as connection:
                connection.execute(insert(table).values(**_event(berth_id, "draft", 3.0)))

        migrate.downgrade(db_url, "0006_ukc")
        assert _dofs(engine) == ["heave"]
        with pytest.raises(IntegrityError, match="ck_alarm_events_dof|CHECK"):
            with engine.begin() as connection:
                connection.execute(insert(table).values(**_event(berth_id, "ukc", 4.0)))
    finally:
        engine.dispose()
