"""Property-based fuzz of the OpenAPI schema (schemathesis) against the ASGI app.

Every operation gets generated requests, valid and invalid by the schema; the responses must
never be a 5xx and must match the documented status codes, content types and schemas.

``positive_data_acceptance`` is left out: some inputs are valid by the JSON Schema and still
refused with a 422 by design, because JSON Schema cannot express them — the content of the
uploaded CSV files, the wall thickness limit ``wall_m ≤ min(a, b)/2``, and joint limits that
differ per joint in ``q_start``.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.specs.openapi.checks import positive_data_acceptance

from api.support import make_settings
from app.api.main import create_app
from app.storage import Storage

MAX_EXAMPLES = 25


# schemathesis starts the app's lifespan itself and keeps it until the process exits; the
# directory is removed at exit too (after the database is closed or not: unlinking is fine).
_DATA_DIR = tempfile.TemporaryDirectory(prefix="motion-transfer-fuzz-")
# Worker processes, as the server runs by default.
_APP = create_app(make_settings(Path(_DATA_DIR.name), executor="process", plan_timeout_s=120.0))
schema = schemathesis.openapi.from_asgi("/openapi.json", _APP)
# A feasibility map is up to 400 plans (tens of seconds each on a loaded machine): it is left
# out here; tests/api/test_feasibility.py covers its bad inputs (4xx), its 503s and its cells.
MAP_PATH = "/api/feasibility"


@pytest.mark.slow
@schema.exclude(path=MAP_PATH).parametrize()
@settings(
    max_examples=MAX_EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
    derandomize=True,
)
def test_no_server_errors_and_no_schema_violations(case: schemathesis.Case) -> None:
    case.call_and_validate(excluded_checks=[positive_data_acceptance])


def test_zz_fuzz_reached_the_planner() -> None:
    """After the fuzz (tests run in file order): it stored plans, so it got past validation."""
    db = make_settings(Path(_DATA_DIR.name)).db_path
    if not db.exists():
        pytest.skip("the fuzz did not run")
    storage = Storage(db)
    try:
        assert storage.count_plans() > 0
    finally:
        storage.close()
