"""transit missions: a mission without a plan (the rover driven to a cell, pump off)

Revision ID: 0008
Revises: 0007
Create Date: 2026-12-17 17:40:00
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0008"
down_revision = "0007"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("mission") as batch:
        batch.alter_column("plan_id", existing_type=sa.Integer(), nullable=True)


def downgrade() -> None:
    op.execute("DELETE FROM mission WHERE plan_id IS NULL")
    with op.batch_alter_table("mission") as batch:
        batch.alter_column("plan_id", existing_type=sa.Integer(), nullable=False)
