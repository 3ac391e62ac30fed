"""Property-based fuzz of the OpenAPI schema (schemathesis) against the ASGI app.

Every operation gets generated requests, valid and invalid by the schema, with **every**
check of schemathesis on: no 5xx, documented status codes, content types, headers and response
schemas, invalid data rejected, valid data accepted, deleted resources gone, created ones
available. Then a stateful phase follows the OpenAPI links (upload → get, plan with it,
delete; plan → get, csv, delete) in generated sequences. ``POST /api/feasibility`` (a map is
up to 400 plans) is fuzzed on its own with fewer examples, every check on as well.

Valid data may be refused with a 422 by design in some operations, because JSON Schema cannot
express the rules (``positive_data_acceptance`` accepts 422 there, and only there): an upload's
CSV content, and for plans the joint limits of ``q_start``, which differ per joint, whether
an (uploaded) demonstration is the task it is planned as, and a library's task kinds; a
library evaluation's instances in all (a setting).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.config import SchemathesisConfig

from api.support import make_settings
from app.api.main import create_app
from app.api.routes.feasibility import MAP_TIMEOUT_FACTOR
from app.storage import Storage

MAX_EXAMPLES = 25
PLAN_TIMEOUT_S = 120.0
# The client waits as long as the server may take to answer (a plan waits for a worker up to
# PLAN_TIMEOUT_S, then works up to PLAN_TIMEOUT_S; a map has MAP_TIMEOUT_FACTOR times it),
# not schemathesis' default 10 s: on a loaded machine (load 20 on 2 cores) a plan of 1 s CPU
# takes 10-20 s of wall time, and a client giving up before the server's own deadline fails
# a request the server answers correctly. The server's 503 comes first; nothing is retried.
REQUEST_TIMEOUT_S = 2 * PLAN_TIMEOUT_S + 30.0
MAP_REQUEST_TIMEOUT_S = MAP_TIMEOUT_FACTOR * PLAN_TIMEOUT_S + 30.0
STARTUP_BOUND_S = 600.0  # a failure bound for the workers' start-up, not a retry
STATEFUL_EXAMPLES = 10
STATEFUL_STEPS = 6

CONFIG = SchemathesisConfig.from_str(
    f"""
    request-timeout = {REQUEST_TIMEOUT_S}

    [checks]
    enabled = true

    [[operations]]
    include-operation-id = "upload_demonstration_api_demonstrations_post"
    checks.positive_data_acceptance.expected-statuses = ["2xx", "404", "409", "422"]

    [[operations]]
    include-operation-id = "create_plan_api_plans_post"
    checks.positive_data_acceptance.expected-statuses = ["2xx", "404", "422"]

    [[operations]]
    include-operation-id = "compare_plans_api_plans_compare_post"
    checks.positive_data_acceptance.expected-statuses = ["2xx", "404", "422"]

    [[operations]]
    include-operation-id = "feasibility_api_feasibility_post"
    request-timeout = {MAP_REQUEST_TIMEOUT_S}
    checks.positive_data_acceptance.expected-statuses = ["2xx", "404", "422"]

    [[operations]]
    include-operation-id = "start_evaluation_api_library_evaluations_post"
    checks.positive_data_acceptance.expected-statuses = ["2xx", "404", "422"]
    """
)

# schemathesis starts the app's lifespan itself and keeps it until the process exits; the
# directory is removed at exit too (after the database is closed or not: unlinking is fine).
_DATA_DIR = tempfile.TemporaryDirectory(prefix="motion-transfer-fuzz-")
# Worker processes, as the server runs by default.
# Library evaluations of at most 2 instances, so that those the fuzz starts end soon, and
# enough of them at once that a valid one is not refused with a 503 (a 5xx fails the fuzz).
_APP = create_app(
    make_settings(
        Path(_DATA_DIR.name),
        executor="process",
        plan_timeout_s=PLAN_TIMEOUT_S,
        evaluation_max_instances=2,
        max_evaluations=64,
    )
)
schema = schemathesis.openapi.from_asgi("/openapi.json", _APP, config=CONFIG)


@pytest.fixture(autouse=True)
def _workers_ready() -> None:
    """Start the app and wait until its worker processes are ready, before each test.

    A worker starts by loading (on a fresh clone: compiling, 10–25 s) the planner's kernels
    and preparing the built-in demonstrations; on a busy machine that took longer than
    schemathesis' 10 s read timeout, and the first plan waited for it and failed. That is the
    start-up's time, not the API's, so this waits for it (no request is retried).

    schemathesis' pytest plugin ends every ASGI lifespan at the teardown of *every* test in
    the session, and the next request starts it again with a new pool: the lifespan started
    at collection (to read the schema) is gone by the time this module runs in the full
    suite, and each test here gets a fresh app. So each test starts it with a health request
    first and waits for that app's workers; waiting on a pool read before the request would
    wait on the closed one for ever.
    """
    response = schema["/api/health"]["GET"].Case().call()
    assert response.status_code == 200, response.text
    pool = _APP.state.service.pool
    deadline = time.monotonic() + STARTUP_BOUND_S
    while pool.ready < pool.workers:
        assert not pool.closed, "the app's pool was closed while its workers started"
        assert time.monotonic() < deadline, f"workers not started in {STARTUP_BOUND_S:g} s"
        time.sleep(0.1)


# A feasibility map is up to 400 plans (seconds each): fuzzed on its own with fewer examples.
MAP_PATH = "/api/feasibility"
MAP_EXAMPLES = 8
# Every operation but the map left out (``include`` is not honoured by ``parametrize`` here).
map_schema = schema.exclude(path_regex=r"^(?!/api/feasibility$)")


@pytest.mark.slow
@schema.exclude(path=MAP_PATH).parametrize()
@settings(
    max_examples=MAX_EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
    derandomize=True,
)
def test_no_server_errors_and_no_schema_violations(case: schemathesis.Case) -> None:
    case.call_and_validate()  # every check


@pytest.mark.slow
@map_schema.parametrize()
@settings(
    max_examples=MAP_EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
    derandomize=True,
)
def test_the_feasibility_map_has_no_server_errors_and_no_schema_violations(
    case: schemathesis.Case,
) -> None:
    case.call_and_validate()  # every check


APIWorkflow = schema.as_state_machine()
TestStatefulWorkflow = pytest.mark.slow(APIWorkflow.TestCase)
TestStatefulWorkflow.settings = settings(
    max_examples=STATEFUL_EXAMPLES,
    stateful_step_count=STATEFUL_STEPS,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
    derandomize=True,
)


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


def test_the_stateful_phase_has_links_to_follow() -> None:
    links = {
        name
        for path in schema.raw_schema["paths"].values()
        for op in path.values()
        for response in op.get("responses", {}).values()
        for name in response.get("links", {})
    }
    assert {"GetDemonstration", "PlanWithDemonstration", "GetPlan", "DeleteCframePlan"} <= links
