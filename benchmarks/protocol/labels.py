"""What every result file says about what it scored: the protocol's version, the agent's track and
fingerprint; and which protocol a trained policy belongs to."""

from __future__ import annotations

import json
from pathlib import Path

from benchmarks.protocol.agents import agent_fingerprint, make_agent
from benchmarks.protocol.plugin import PLUGIN_KIND, parse_spec
from benchmarks.protocol.rules import PRIVILEGED, PROTOCOL_VERSION
from kitchen_sim.protocols import check_protocol


def agent_track(spec: str) -> str:
    """The track an agent's results belong to: a plug-in's own, `privileged` for the expert,
    `vision` for the rest (the project's policies see the images and the task only)."""
    kind = spec.partition(":")[0]
    if kind == PLUGIN_KIND:
        return parse_spec(spec)["track"]
    return PRIVILEGED if kind == "expert" else "vision"


def protocol_version(protocol: int = 1) -> str:
    """The version string a result of `protocol` carries: "1.0" (the paper's layouts), "2.0"."""
    return PROTOCOL_VERSION if check_protocol(protocol) == 1 else f"{protocol}.0"


def agent_protocol(spec: str) -> int | None:
    """The protocol a trained policy's episodes were drawn under (a run's `summary.json`, an
    export's `deploy.json`: its `protocol`, 1 where absent), or None for an agent that was not
    trained on a dataset (expert, plug-ins)."""
    kind, _, body = spec.partition(":")
    if kind not in ("run", "export"):
        return None
    record = Path(body) / ("summary.json" if kind == "run" else "deploy.json")
    try:
        return int(json.loads(record.read_text()).get("protocol", 1))
    except (OSError, ValueError, AttributeError, TypeError):
        return 1


def check_agent_protocol(spec: str, protocol: int) -> None:
    """A ValueError when `spec` is a policy trained under another protocol than `protocol`."""
    trained = agent_protocol(spec)
    if trained is not None and trained != protocol:
        raise ValueError(f"{spec.partition(':')[2]} was trained on protocol {trained}'s episodes and cannot be "
                         f"scored under protocol {protocol}: give --protocol {trained}")


def result_labels(spec: str, protocol: int = 1) -> dict:
    """What every result file says about what it scored: the protocol version, the track and
    the agent's fingerprint (`benchmarks.protocol.agents.agent_fingerprint`, also its cache key); and
    `image_scale` for an agent that saw images of another size than the benchmark's (a policy
    trained on `mgu demos --image-scale` data), whose results compare only with that size's."""
    labels = {"protocol_version": protocol_version(protocol), "track": agent_track(spec), "fingerprint": agent_fingerprint(spec)}
    scale = make_agent(spec).image_scale
    if scale != 1.0:
        labels["image_scale"] = scale
    return labels
