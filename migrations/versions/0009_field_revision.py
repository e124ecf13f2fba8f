"""each field's revision (edits to its cell size, corner, rotation or soil count up, so a
plan says which version of the field it was made for), and whether its corner was given

Revision ID: 0009
Revises: 0008
Create Date: 2026-12-17 20:40:00
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0009"
down_revision = "0008"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("field") as batch:
        batch.add_column(sa.Column("revision", sa.Integer(), nullable=False, server_default="1"))
        batch.add_column(
            sa.Column("located", sa.Boolean(), nullable=False, server_default=sa.true())
        )
    # Fields made before: a corner at the API's default was, as far as anyone can tell, not
    # given (the demo location of app.schemas.common).
    field = sa.table("field", sa.column("located"), sa.column("lat"), sa.column("lon"))
    op.execute(
        field.update()
        .where(field.c.lat == 20.0586, field.c.lon == 110.3238)
        .values(located=sa.false())
    )


def downgrade() -> None:
    with op.batch_alter_table("field") as batch:
        batch.drop_column("located")
        batch.drop_column("revision")
