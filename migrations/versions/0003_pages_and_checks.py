"""participant pages: time on each page, the device measured at entry, check results

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-19 22:00:00
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = '0003'
down_revision = '0002'
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table('participants', schema=None) as batch_op:
        batch_op.add_column(sa.Column('device', sa.JSON(), nullable=True))
        batch_op.add_column(sa.Column('checks', sa.JSON(), nullable=False,
                                      server_default=sa.text("'{}'")))
    op.create_table(
        'page_visits',
        sa.Column('id', sa.Integer(), nullable=False),
        sa.Column('participant_id', sa.Integer(), nullable=False),
        sa.Column('page_index', sa.Integer(), nullable=False),
        sa.Column('kind', sa.String(length=20), nullable=False),
        sa.Column('name', sa.String(length=60), nullable=True),
        sa.Column('entered_at', sa.DateTime(timezone=True), nullable=False),
        sa.Column('left_at', sa.DateTime(timezone=True), nullable=True),
        sa.Column('active_ms', sa.Float(), nullable=True),
        sa.Column('hidden_ms', sa.Float(), nullable=True),
        sa.Column('shown_count', sa.Integer(), nullable=False),
        sa.ForeignKeyConstraint(['participant_id'], ['participants.id'],
                                name=op.f('fk_page_visits_participant_id_participants')),
        sa.PrimaryKeyConstraint('id', name=op.f('pk_page_visits')),
        sa.UniqueConstraint('participant_id', 'page_index',
                            name=op.f('uq_page_visits_participant_id_page_index')),
    )
    with op.batch_alter_table('page_visits', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_page_visits_participant_id'), ['participant_id'],
                              unique=False)


def downgrade() -> None:
    with op.batch_alter_table('page_visits', schema=None) as batch_op:
        batch_op.drop_index(batch_op.f('ix_page_visits_participant_id'))
    op.drop_table('page_visits')
    with op.batch_alter_table('participants', schema=None) as batch_op:
        batch_op.drop_column('checks')
        batch_op.drop_column('device')
