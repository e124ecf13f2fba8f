"""the water balance: each field's root zone and crop (FAO-56), its weather a day, and
water given by hand

Revision ID: 0011
Revises: 0010
Create Date: 2026-12-19 03:30:00
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

from app.db import UTCDateTime

revision = "0011"
down_revision = "0010"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("field") as batch:
        batch.add_column(sa.Column("taw_mm", sa.Float(), nullable=False, server_default="1.0"))
        batch.add_column(sa.Column("root_depth_m", sa.Float(), nullable=True))
        batch.add_column(sa.Column("crop_kc", sa.Float(), nullable=False, server_default="1.0"))
        batch.add_column(sa.Column("stress_p", sa.Float(), nullable=False, server_default="0.5"))
        batch.add_column(
            sa.Column("irrigation_efficiency", sa.Float(), nullable=False, server_default="1.0")
        )
    op.create_table(
        "weather_day",
        sa.Column("id", sa.Integer(), primary_key=True),
        sa.Column(
            "field_id", sa.Integer(), sa.ForeignKey("field.id", ondelete="CASCADE"), nullable=False
        ),
        sa.Column("day", sa.Date(), nullable=False),
        sa.Column("et0_mm", sa.Float(), nullable=False),
        sa.Column("rain_mm", sa.Float(), nullable=False),
        sa.Column("et0_source", sa.String(20), nullable=False),
        sa.Column("tmin_c", sa.Float(), nullable=True),
        sa.Column("tmax_c", sa.Float(), nullable=True),
        sa.Column("rh_mean", sa.Float(), nullable=True),
        sa.Column("wind_m_s", sa.Float(), nullable=True),
        sa.Column("solar_mj_m2", sa.Float(), nullable=True),
        sa.Column("created_at", UTCDateTime(), nullable=False),
        sa.UniqueConstraint("field_id", "day", name="uq_weather_field_day"),
    )
    op.create_table(
        "hand_water",
        sa.Column("id", sa.Integer(), primary_key=True),
        sa.Column(
            "field_id", sa.Integer(), sa.ForeignKey("field.id", ondelete="CASCADE"), nullable=False
        ),
        sa.Column("given_at", UTCDateTime(), nullable=False),
        sa.Column("litres_per_cell", sa.Float(), nullable=False),
        sa.Column("cells", sa.JSON(), nullable=False),
        sa.Column("note", sa.String(200), nullable=False),
        sa.Column("created_at", UTCDateTime(), nullable=False),
    )
    op.create_index("ix_hand_water_field_id", "hand_water", ["field_id"])


def downgrade() -> None:
    op.drop_index("ix_hand_water_field_id", "hand_water")
    op.drop_table("hand_water")
    op.drop_table("weather_day")
    with op.batch_alter_table("field") as batch:
        for name in ("irrigation_efficiency", "stress_p", "crop_kc", "root_depth_m", "taw_mm"):
            batch.drop_column(name)
