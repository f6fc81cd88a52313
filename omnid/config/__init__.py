"""Layered configuration loading with sources, validation and clear errors.

```python
from omnid.config import load_config, ConfigError
cfg = load_config(preset="paper", files=[Path("my.toml")], env=os.environ,
                  sets=["friction.mu_max=0.3"])
cfg.robot_params(); cfg.build(FirmwareParams); cfg.value("bus.channel"); cfg.source("bus.channel")
```
"""

from omnid.config.errors import ConfigError
from omnid.config.loader import (
    DEFAULT_PRESET,
    ENV_PREFIX,
    ENV_SEPARATOR,
    Config,
    available_presets,
    load_config,
    schema_index,
)

__all__ = [
    "DEFAULT_PRESET",
    "ENV_PREFIX",
    "ENV_SEPARATOR",
    "Config",
    "ConfigError",
    "available_presets",
    "load_config",
    "schema_index",
]
