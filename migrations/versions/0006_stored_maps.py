"""stored maps: each round keeps the map it was played on; per-study map secrets

Revision ID: 0006
Revises: 0005
Create Date: 2027-01-20 10:00:00
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = '0006'
down_revision = '0005'
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table('rounds', schema=None) as batch_op:
        batch_op.add_column(sa.Column('map_text', sa.Text(), nullable=True))
        batch_op.add_column(sa.Column('map_source', sa.String(length=12), nullable=True))
        batch_op.add_column(sa.Column('map_seed', sa.BigInteger(), nullable=True))
    op.create_table(
        'map_secrets',
        sa.Column('study_slug', sa.String(length=64), nullable=False),
        sa.Column('secret', sa.String(length=64), nullable=False),
        sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
        sa.PrimaryKeyConstraint('study_slug', name=op.f('pk_map_secrets')),
    )


def downgrade() -> None:
    op.drop_table('map_secrets')
    with op.batch_alter_table('rounds', schema=None) as batch_op:
        batch_op.drop_column('map_seed')
        batch_op.drop_column('map_source')
        batch_op.drop_column('map_text')
