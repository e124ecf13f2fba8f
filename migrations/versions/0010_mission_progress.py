"""a mission's phase (the rover state machine's, app.rover.machine) and its progress
(part, item, a stop's seconds left), stored as they change so a restarted server takes
the mission up where it was

Revision ID: 0010
Revises: 0009
Create Date: 2026-12-19 01:00:00
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0010"
down_revision = "0009"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("mission") as batch:
        batch.add_column(
            sa.Column("phase", sa.String(20), nullable=False, server_default="uploaded")
        )
        batch.add_column(sa.Column("progress", sa.JSON(), nullable=True))
    # Missions that ended before: their phase is their state.
    mission = sa.table("mission", sa.column("phase"), sa.column("state"))
    op.execute(
        mission.update()
        .where(mission.c.state.in_(("complete", "stopped", "interrupted")))
        .values(phase=mission.c.state)
    )
    op.execute(mission.update().where(mission.c.state == "running").values(phase="driving"))


def downgrade() -> None:
    with op.batch_alter_table("mission") as batch:
        batch.drop_column("progress")
        batch.drop_column("phase")
