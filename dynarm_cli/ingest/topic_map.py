"""Topic maps: which bag topic and message field holds which dynarm quantity.

A topic map is a YAML file (schema in ``docs/robot-logs.md``); dynarm ships the map of the
authors' ROS system as :data:`DEFAULT_TOPIC_MAP` (``jsk_dynarm``). ``{ns}`` in a topic name is the
robot namespace (the map's ``namespace``, or the one the user passes).

Every problem with a map file is a :class:`~dynarm_cli.ingest.errors.TopicMapError` with one line::

    <file>: <dotted.key>: <problem> (allowed: <what is allowed>)
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PrivateAttr,
    field_validator,
    model_validator,
)

from dynarm_cli.config import one_line, read_yaml, require_mapping, validate_model
from dynarm_cli.ingest.errors import TopicMapError
from dynarm_cli.resources import default_topic_map_file
from dynarm_cli.runs.quantities import QUANTITIES

#: The map of the authors' ROS system, shipped with dynarm.
DEFAULT_TOPIC_MAP = default_topic_map_file()

Interp = Literal["linear", "hold"]


def _field_spec(value: object) -> object:
    """Accept the short form ``field: quantity``."""
    return {"quantity": value} if isinstance(value, str) else value


class FieldSpec(BaseModel):
    """One message field → one quantity."""

    model_config = ConfigDict(extra="forbid")

    quantity: str
    scale: float = 1.0
    interp: Interp | None = None

    @field_validator("quantity")
    @classmethod
    def _known(cls, value: str) -> str:
        if value not in QUANTITIES:
            raise ValueError(f"unknown quantity {value!r} (allowed: {', '.join(QUANTITIES)})")
        return value


class TopicSpec(BaseModel):
    """One topic of the map.

    Attributes:
        topic: topic name; ``{ns}`` is replaced by the namespace.
        type: expected message type (``pkg/msg/Name``; ``pkg/Name`` accepted); a bag topic of
            another type is skipped with a reason.
        time: ``header`` (``header.stamp``; the default for messages with a header) or
            ``receive`` (the bag's receive time; always used for headerless messages and for
            messages whose stamp is zero).
        names: element names of array fields: ``null`` (the message's ``name`` list, e.g.
            ``JointState``), a list, or a pattern with ``{i}`` (1-based index), e.g.
            ``"thrust{i}"``.
        demux: ``frame_id``: each message carries one element, named by the last ``/`` part of
            ``header.frame_id`` (or by ``frame_names``).
        frame_names: ``frame_id`` → element name, for ``demux``.
        fields: message field path (dotted; ``""`` = the whole message) → quantity.
        use: ``false`` lists a topic that is known but not decoded.
        note: free text (docs, ``dynarm info``).
    """

    model_config = ConfigDict(extra="forbid")

    topic: str = Field(min_length=1)
    type: str | None = None
    time: Literal["header", "receive"] | None = None
    names: str | list[str] | None = None
    demux: Literal["frame_id"] | None = None
    frame_names: dict[str, str] = Field(default_factory=dict)
    fields: dict[str, Annotated[FieldSpec, BeforeValidator(_field_spec)]] = Field(
        default_factory=dict
    )
    use: bool = True
    note: str = ""

    @field_validator("type")
    @classmethod
    def _normalise_type(cls, value: str | None) -> str | None:
        if value is None:
            return None
        parts = value.strip("/").split("/")
        if len(parts) == 2:
            parts = [parts[0], "msg", parts[1]]
        if len(parts) != 3 or not all(parts):
            raise ValueError(f"bad message type {value!r} (allowed: pkg/msg/Name or pkg/Name)")
        return "/".join(parts)

    @field_validator("names")
    @classmethod
    def _pattern(cls, value: str | list[str] | None) -> str | list[str] | None:
        if isinstance(value, str) and "{i}" not in value:
            raise ValueError(
                f"names pattern {value!r} has no {{i}} (allowed: null, a list of names, or a "
                "pattern such as 'thrust{i}')"
            )
        return value

    @model_validator(mode="after")
    def _needs_fields(self) -> TopicSpec:
        if self.use and not self.fields:
            raise ValueError(
                "a used topic needs at least one entry in fields (allowed: field: quantity, or "
                "use: false)"
            )
        return self


class TopicMap(BaseModel):
    """A whole topic map (see the module docstring)."""

    model_config = ConfigDict(extra="forbid")

    version: Literal[1] = 1
    name: str = Field(min_length=1)
    description: str = ""
    namespace: str = ""
    grid_topic: str | None = None
    rename: dict[str, str] = Field(default_factory=dict)
    topics: list[TopicSpec] = Field(min_length=1)

    _source: str = PrivateAttr(default="")

    @property
    def source(self) -> str:
        """File the map was read from."""
        return self._source

    def resolved(self, namespace: str | None = None) -> TopicMap:
        """Copy with ``{ns}`` replaced by ``namespace`` (default: the map's own)."""
        ns = self.namespace if namespace is None else namespace
        ns = "/" + ns.strip("/") if ns.strip("/") else ""

        def sub(text: str) -> str:
            out = text.replace("{ns}", ns)
            return "/" + out.lstrip("/") if out else out

        topics = [
            t.model_copy(
                update={
                    "topic": sub(t.topic),
                    "frame_names": {
                        k.replace("{ns}", ns.strip("/")): v for k, v in t.frame_names.items()
                    },
                }
            )
            for t in self.topics
        ]
        out = self.model_copy(
            update={
                "namespace": ns,
                "topics": topics,
                "grid_topic": sub(self.grid_topic) if self.grid_topic else None,
            }
        )
        out._source = self._source
        return out

    def topic(self, name: str) -> TopicSpec | None:
        """The entry of topic ``name`` (after :meth:`resolved`)."""
        return next((t for t in self.topics if t.topic == name), None)


# -- reading ------------------------------------------------------------------------------------


def _fail(source: str, message: str) -> TopicMapError:
    return TopicMapError(one_line(f"{source}: {message}"))


def parse_topic_map(data: object, source: str) -> TopicMap:
    """Validate parsed YAML as a topic map.

    Raises:
        TopicMapError: one line naming the file, the key and the problem
            (:func:`dynarm_cli.config.format_validation_error`; list items are labelled with
            their topic, ``topics[2](/joint_states).fields``).
    """
    mapping = require_mapping(data, source, TopicMap, error=TopicMapError)
    out = validate_model(TopicMap, mapping, source, error=TopicMapError, label_key="topic")
    out._source = source
    seen: set[str] = set()
    for i, t in enumerate(out.topics):
        if t.topic in seen:
            raise _fail(source, f"topics[{i}]({t.topic}).topic: duplicate topic")
        seen.add(t.topic)
    return out


def load_topic_map(path: Path | None = None, namespace: str | None = None) -> TopicMap:
    """Read, validate and resolve a topic map (default: :data:`DEFAULT_TOPIC_MAP`).

    The file is read by :func:`dynarm_cli.config.read_yaml` (size bound, duplicate keys
    rejected, YAML 1.2 numbers).

    Args:
        path: topic-map YAML, or ``None`` for the shipped authors' map.
        namespace: robot namespace replacing ``{ns}`` (default: the map's ``namespace``).

    Raises:
        TopicMapError: missing file, YAML syntax error or a schema violation.
    """
    path = DEFAULT_TOPIC_MAP if path is None else Path(path)
    doc = read_yaml(path, kind="topic map", error=TopicMapError)
    return parse_topic_map(doc.data, doc.source).resolved(namespace)
