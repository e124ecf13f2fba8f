"""driven missions: parts, stops, forecast, track samples; per-cell rover readings

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-13 17:00:00
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0003"
down_revision = "0002"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("mission", schema=None) as batch_op:
        batch_op.add_column(sa.Column("parts", sa.JSON(), nullable=False, server_default="[]"))
        batch_op.add_column(sa.Column("stops", sa.JSON(), nullable=False, server_default="[]"))
        batch_op.add_column(sa.Column("forecast", sa.JSON(), nullable=False, server_default="{}"))
        batch_op.add_column(sa.Column("reason", sa.Text(), nullable=True))
    with op.batch_alter_table("reading", schema=None) as batch_op:
        batch_op.add_column(sa.Column("samples", sa.Integer(), nullable=False, server_default="1"))
    op.create_table(
        "mission_sample",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("mission_id", sa.Integer(), nullable=False),
        sa.Column("t", sa.Float(), nullable=False),
        sa.Column("lat", sa.Float(), nullable=False),
        sa.Column("lon", sa.Float(), nullable=False),
        sa.Column("flow", sa.Float(), nullable=False),
        sa.Column("drought", sa.Float(), nullable=True),
        sa.ForeignKeyConstraint(
            ["mission_id"],
            ["mission.id"],
            name=op.f("fk_mission_sample_mission_id_mission"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_mission_sample")),
    )
    op.create_index("ix_mission_sample_mission_t", "mission_sample", ["mission_id", "t"])


def downgrade() -> None:
    op.drop_index("ix_mission_sample_mission_t", table_name="mission_sample")
    op.drop_table("mission_sample")
    with op.batch_alter_table("reading", schema=None) as batch_op:
        batch_op.drop_column("samples")
    with op.batch_alter_table("mission", schema=None) as batch_op:
        batch_op.drop_column("reason")
        batch_op.drop_column("forecast")
        batch_op.drop_column("stops")
        batch_op.drop_column("parts")
