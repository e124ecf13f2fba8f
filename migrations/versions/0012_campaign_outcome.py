"""a campaign's outcome: how one that ended complete ended (every cruise driven, or an
irrigation day that ran out of needy crop or of working time)

Revision ID: 0012
Revises: 0011
Create Date: 2026-12-23 16:10:00
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0012"
down_revision = "0011"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("campaign") as batch:
        batch.add_column(sa.Column("outcome", sa.Text(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("campaign") as batch:
        batch.drop_column("outcome")
