"""an index for each sensor's newest reading

Revision ID: 0004
Revises: 0003
Create Date: 2026-12-14 04:30:00
"""

from __future__ import annotations

from alembic import op

revision = "0004"
down_revision = "0003"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_index(
        "ix_reading_field_sensor_time",
        "reading",
        ["field_id", "sensor_id", "measured_at", "id"],
        unique=False,
    )


def downgrade() -> None:
    op.drop_index("ix_reading_field_sensor_time", table_name="reading")
