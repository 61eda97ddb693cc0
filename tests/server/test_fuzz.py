"""Property-based fuzzing of the whole API with schemathesis (`schemathesis run`), against a real
`legs serve`: every operation of the OpenAPI schema, once with the operator token and once without.

Schemathesis generates inputs from each operation's schema (its coverage phase: boundary and
invalid values; its fuzzing phase: Hypothesis examples) and checks every answer: no 5xx, a status
code the schema documents, the documented content type and headers, a body that matches the
documented schema, and invalid input refused with a 4xx. Slow (about a minute per run with the
default 100 examples per operation; SCHEMATHESIS_EXAMPLES sets it): CI runs it with `-m slow`.
(schemathesis's pytest plugin cannot load a schema lazily under pytest 9, hence its CLI.)
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from tests.server.server_support import spawned_serve

TOKEN = "fuzz-token"
EXAMPLES = os.environ.get("SCHEMATHESIS_EXAMPLES", "100")
CHECKS = ",".join(
    (
        "not_a_server_error",
        "status_code_conformance",
        "content_type_conformance",
        "response_headers_conformance",
        "response_schema_conformance",
        "negative_data_rejection",
    )
)
SCHEMATHESIS = Path(sys.executable).with_name("schemathesis")

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not SCHEMATHESIS.exists(), reason="needs schemathesis (the dev extra)"),
]


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """`legs serve` (simulated robot, no 3D view, the greedy solver); yields its base URL."""
    with spawned_serve(tmp_path_factory.mktemp("fuzz"), TOKEN, "--no-3d", "--solver", "greedy") as base:
        yield base


@pytest.mark.parametrize("who", ["operator", "visitor"])
def test_no_input_gives_a_server_error_or_breaks_the_schema(served: str, who: str):
    auth = ["-H", f"Authorization: Bearer {TOKEN}"] if who == "operator" else []
    cmd = [
        str(SCHEMATHESIS), "run", f"{served}/openapi.json", "--checks", CHECKS, "--max-examples", EXAMPLES,
        "--request-timeout", "60", "--no-color", *auth,
    ]  # fmt: skip
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=1200)
    summary = run.stdout[run.stdout.rfind("SUMMARY") :]
    print(summary)
    assert run.returncode == 0, run.stdout[-20_000:] + run.stderr[-5_000:]
    paths = httpx.get(served + "/openapi.json", timeout=5).json()["paths"]
    operations = sum(len(methods) for methods in paths.values())
    assert f"Tested: {operations}" in summary  # every operation of the schema, none skipped
    assert httpx.get(served + "/healthz", timeout=5).status_code == 200  # the server is still up
