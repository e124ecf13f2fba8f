"""a field's daily irrigation schedule: an irrigation-day campaign started by the server
at a local time each day

Revision ID: 0013
Revises: 0012
Create Date: 2026-12-23 16:40:00
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

from app.db import UTCDateTime

revision = "0013"
down_revision = "0012"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "irrigation_schedule",
        sa.Column("id", sa.Integer(), primary_key=True),
        sa.Column(
            "field_id", sa.Integer(), sa.ForeignKey("field.id", ondelete="CASCADE"), nullable=False
        ),
        sa.Column("at", sa.Time(), nullable=False),
        sa.Column("timezone", sa.String(64), nullable=False),
        sa.Column("enabled", sa.Boolean(), nullable=False),
        sa.Column("request", sa.JSON(), nullable=False),
        sa.Column("last_run_at", UTCDateTime(), nullable=True),
        sa.Column("last_campaign_id", sa.Integer(), nullable=True),
        sa.Column("last_outcome", sa.Text(), nullable=True),
        sa.Column("created_at", UTCDateTime(), nullable=False),
        sa.Column("updated_at", UTCDateTime(), nullable=False),
    )
    op.create_index(
        "ix_irrigation_schedule_field_id", "irrigation_schedule", ["field_id"], unique=True
    )


def downgrade() -> None:
    op.drop_index("ix_irrigation_schedule_field_id", table_name="irrigation_schedule")
    op.drop_table("irrigation_schedule")
