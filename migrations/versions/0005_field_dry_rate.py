"""each field's drying rate, which ages its readings for the dose

Revision ID: 0005
Revises: 0004
Create Date: 2026-12-17 10:30:00
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0005"
down_revision = "0004"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("field") as batch:
        batch.add_column(
            sa.Column("dry_rate_per_day", sa.Float(), nullable=False, server_default="0.05")
        )


def downgrade() -> None:
    with op.batch_alter_table("field") as batch:
        batch.drop_column("dry_rate_per_day")
