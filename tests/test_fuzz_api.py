"""The API driven from its own OpenAPI spec (schemathesis): no input ever gets a 5xx,
and every response matches the documented schema. Its own server: fuzzing changes state."""

import math

import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings

from tests.conftest import start_server


@pytest.fixture(scope="module")
def fuzz_server():
    s = start_server("--scenario", "nail")
    yield s
    s.stop()


def operations(server):
    schema = schemathesis.openapi.from_url(server.url + "/openapi.json")
    return [op.ok() for op in schema.get_all_operations()]


def test_every_operation_fuzzed_no_5xx_and_valid_responses(fuzz_server):
    ops = operations(fuzz_server)
    assert len(ops) >= 11
    seen = []
    for op in ops:
        @settings(max_examples=30, deadline=None, database=None,
                  suppress_health_check=list(HealthCheck))
        @given(case=op.as_strategy())
        def fuzz(case):
            response = case.call(base_url=fuzz_server.url, timeout=10)
            assert response.status_code < 500, (case.path, case.body, response.text)
            # Cross-field rules (eqs. 40-42, sub-step resolution, ...) are not in the schema,
            # so a schema-valid body may be refused with a 422: that is correct here.
            case.validate_response(response, checks=[
                schemathesis.checks.not_a_server_error,
                schemathesis.checks.response_schema_conformance,
                schemathesis.checks.content_type_conformance,
                schemathesis.checks.negative_data_rejection])

        fuzz()
        seen.append(f"{op.method.upper()} {op.path}")
    assert "PATCH /api/params" in seen and "PUT /api/operator" in seen


def test_after_fuzzing_the_simulation_is_alive_and_finite(fuzz_server):
    st = fuzz_server.client.get("/api/state").json()
    assert fuzz_server.client.get("/api/health").json()["runner_alive"]
    assert all(v is None or math.isfinite(v) for v in st.values() if isinstance(v, float))
