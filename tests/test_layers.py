"""The package's layers: the import-linter contracts of pyproject.toml, and no import circles.

The contracts (``[tool.importlinter]``) say workflow > viz > packing | sintering > measure > core:
a module imports only from its own layer or the layers below. The tests run them on the real
import graph (kept), on the same graph with one deliberate upward import (must break), and check
that no module imports itself through a chain of others.
"""

from __future__ import annotations

import re
from pathlib import Path

import grimp
import pytest
from importlinter import configuration
from importlinter.application import use_cases
from importlinter.application.app_config import settings as importlinter_settings

configuration.configure()  # import-linter's own wiring (graph builder, option readers)

PYPROJECT = str(Path(__file__).resolve().parents[1] / "pyproject.toml")


class _GraphWithExtraImport:
    """Wraps the configured graph builder and adds one import to every graph it builds."""

    def __init__(self, builder, importer: str, imported: str):
        self.builder, self.importer, self.imported = builder, importer, imported

    def build(self, **kwargs):
        graph = self.builder.build(**kwargs)
        graph.add_import(importer=self.importer, imported=self.imported)
        return graph


def _lint(capsys) -> tuple[bool, str]:
    """Run import-linter on pyproject.toml's contracts: (passed, its report)."""
    code = use_cases.lint_imports(
        config_filename=PYPROJECT, cache_dir=None, no_logo=True, is_debug_mode=True
    )
    return code == use_cases.SUCCESS, capsys.readouterr().out


def test_layer_contracts_are_kept(capsys):
    passed, out = _lint(capsys)
    assert passed, out
    assert "2 kept, 0 broken" in out


@pytest.mark.parametrize(
    ("importer", "imported"),
    [
        ("voxsinter.core.sizes", "voxsinter.workflow.study"),  # core reaching up to workflow
        ("voxsinter.measure.image.render", "voxsinter.sintering.lpr"),  # measure reaching up
        ("voxsinter.packing.deposition", "voxsinter.sintering.isotropic"),  # two siblings
        ("voxsinter.measure.image.render", "voxsinter.measure.spheres.exact"),  # independence
    ],
)
def test_a_deliberate_upward_import_breaks_a_contract(monkeypatch, capsys, importer, imported):
    builder = _GraphWithExtraImport(importlinter_settings.GRAPH_BUILDER, importer, imported)
    monkeypatch.setattr(importlinter_settings, "GRAPH_BUILDER", builder)
    passed, out = _lint(capsys)
    assert not passed
    broken = re.search(r"Contracts: (\d+) kept, (\d+) broken", out)
    assert broken and int(broken.group(2)) >= 1, out
    assert f"{importer} -> {imported}" in out


def test_no_module_imports_itself_through_others():
    graph = grimp.build_graph("voxsinter", cache_dir=None)
    circles = []
    for module in sorted(graph.modules):
        for imported in graph.find_modules_directly_imported_by(module):
            if imported == module or imported == "voxsinter":
                continue
            back = graph.find_shortest_chain(importer=imported, imported=module)
            if back:
                circles.append(" -> ".join([module, *back]))
    assert circles == []
