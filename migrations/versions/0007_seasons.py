"""seasons: simulated seasons as background jobs

Revision ID: 0007
Revises: 0006
Create Date: 2026-12-17 17:00:00
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

from app.db import UTCDateTime

revision = "0007"
down_revision = "0006"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "season",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("field_id", sa.Integer(), nullable=False),
        sa.Column("request", sa.JSON(), nullable=False),
        sa.Column("result", sa.JSON(), nullable=True),
        sa.Column("created_at", UTCDateTime(), nullable=False),
        sa.ForeignKeyConstraint(
            ["field_id"], ["field.id"], name=op.f("fk_season_field_id_field"), ondelete="CASCADE"
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_season")),
    )
    with op.batch_alter_table("season") as batch:
        batch.create_index(batch.f("ix_season_field_id"), ["field_id"], unique=False)
    with op.batch_alter_table("job") as batch:
        batch.alter_column("plan_id", existing_type=sa.Integer(), nullable=True)
        batch.add_column(sa.Column("season_id", sa.Integer(), nullable=True))
        batch.create_foreign_key(
            batch.f("fk_job_season_id_season"), "season", ["season_id"], ["id"], ondelete="CASCADE"
        )
        batch.create_index(batch.f("ix_job_season_id"), ["season_id"], unique=False)


def downgrade() -> None:
    op.execute("DELETE FROM job WHERE plan_id IS NULL")
    with op.batch_alter_table("job") as batch:
        batch.drop_index(batch.f("ix_job_season_id"))
        batch.drop_constraint(batch.f("fk_job_season_id_season"), type_="foreignkey")
        batch.drop_column("season_id")
        batch.alter_column("plan_id", existing_type=sa.Integer(), nullable=False)
    with op.batch_alter_table("season") as batch:
        batch.drop_index(batch.f("ix_season_field_id"))
    op.drop_table("season")
