"""Markers that several test modules share."""

import pytest

CPU_BOUND = pytest.mark.xdist_group("cpu")
"""Tests that keep a core busy (training, Ray, the wheel build). ``make test`` runs pytest-xdist
with ``--dist loadgroup``, so this whole group runs on one worker, one test at a time, and the
other workers' real-time tests (stub vehicles and missions at a speed-up) are never starved of
CPU on a 2-core machine."""
