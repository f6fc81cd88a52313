"""Renderings of configuration: ``config show`` (TOML/JSON with sources), the example file."""

from __future__ import annotations

import json
import textwrap

from omnid.config.loader import ENV_PREFIX, ENV_SEPARATOR, Config
from omnid.config.schema_index import KeyInfo, SchemaIndex
from omnid.config.values import format_value, jsonable
from omnid.schema import allowed_text

EXAMPLE_COMMAND = "omnid config example > systemd/omnid.toml.example"


def render_toml(cfg: Config) -> str:
    """Merged configuration as TOML, each value followed by ``# <source>``."""
    lines = [f"# omnid configuration (preset: {cfg.preset or 'none'}); comments name each source"]
    for section, infos in cfg.index.sections.items():
        lines.append("")
        lines.append(f"[{section}]")
        rows = [(f"{i.name} = {format_value(cfg.value(i.key))}", cfg.source(i.key)) for i in infos]
        width = max((len(text) for text, _ in rows), default=0)
        lines.extend(f"{text.ljust(width)}  # {source}" for text, source in rows)
    return "\n".join(lines) + "\n"


def render_json(cfg: Config) -> str:
    """Merged configuration as JSON: ``{"section.key": {"value", "source", "unit"}}``."""
    data = {
        key: {
            "value": jsonable(cfg.value(key)),
            "source": cfg.source(key),
            "unit": cfg.index.keys[key].unit,
        }
        for key in cfg
    }
    return json.dumps({"preset": cfg.preset, "values": data}, indent=2) + "\n"


def env_name(key: str) -> str:
    """The variable setting ``key``: ``friction.mu_max`` -> ``OMNID_FRICTION__MU_MAX``."""
    section, _, name = key.partition(".")
    return f"{ENV_PREFIX}{section.upper()}{ENV_SEPARATOR}{name.upper()}"


def _describe(info: KeyInfo) -> list[str]:
    unit = info.unit or "-"
    lines = textwrap.wrap(info.doc, width=96) if info.doc else []
    lines.append(f"unit: {unit}; allowed: {allowed_text(info.field)}; env: {env_name(info.key)}")
    return ["# " + line for line in lines]


def render_example(index: SchemaIndex) -> str:
    """Every key with its documentation, unit, allowed values and default (commented out)."""
    out = [
        "# omnid configuration file: every key, with its unit, allowed values and default.",
        "# Generated from the parameter schema (do not edit by hand) by",
        f"#   {EXAMPLE_COMMAND}",
        "#",
        "# Layers, later wins: built-in defaults < --preset (default 'paper')",
        "# < this file (--config) < OMNID_SECTION__KEY environment variables",
        "# < --set section.key=VALUE flags. Keys are commented out, so a copy of this",
        "# file changes nothing until you uncomment a line.",
        "# Sources in square brackets ([Rajaie], [maxon RE40], ...) are listed under",
        "# References in docs/physics.md.",
    ]
    for section, infos in index.sections.items():
        out.extend(["", f"[{section}]"])
        for info in infos:
            out.extend(_describe(info))
            out.append(f"# {info.name} = {format_value(info.default)}")
            out.append("")
        if out[-1] == "":
            out.pop()
    return "\n".join(out) + "\n"
