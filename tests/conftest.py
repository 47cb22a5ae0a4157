import pytest

from catenaria.case import load_case


@pytest.fixture
def make_case():
    """Build a validated case from a nested dict (defaults filled in by the Case model)."""
    return lambda data: load_case(data)
