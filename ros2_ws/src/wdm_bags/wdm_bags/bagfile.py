"""rosbag2-layout bags with MCAP storage: writer, reader, recovery.  Pure Python (no rclpy).

A bag is a directory with ``metadata.yaml`` (rosbag2 metadata version 9, as Jazzy writes it)
and one ``<dir name>_0.mcap`` file (profile ``ros2``, message encoding ``cdr``, schemas
``ros2msg`` with the dependencies appended the way rosbag2's LocalMessageDefinitionSource
does, channel metadata ``offered_qos_profiles`` and ``topic_type_hash``).  The MCAP records
are written by the ``mcap`` library's Writer.

Crash safety: the writer closes the open chunk and flushes (and by default fsyncs) the file
every ``flush_period_s`` (0.5 s), so a SIGKILL or power loss loses at most that much plus the
chunk being written.  ``recover_bag`` reads every complete record of such a file and writes
a new, indexed MCAP and a ``metadata.yaml``.

Times are integers in nanoseconds since the Unix epoch throughout.
"""

import heapq
import os
import struct
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO, Callable, Dict, Iterable, Iterator, List, Optional, Tuple

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.writer import CompressionType, Writer

METADATA_VERSION = 9
ROS_DISTRO = 'jazzy'
RUN_CONFIG_RECORD = 'wdm_run_config'
INFINITE_NS = 0x7FFFFFFFFFFFFFFF
LIBRARY = 'wdm_bags 0.1.0 (mcap python writer)'

def dump_yaml(value: Any) -> str:
    """Block-style YAML of nested dicts/lists/scalars, keys in insertion order (rosbag2's order),
    one line per scalar; no trailing newline.  PyYAML's safe emitter."""
    return str(yaml.safe_dump(value, sort_keys=False, default_flow_style=False, allow_unicode=True,
                              width=1 << 30)).rstrip('\n')


# ---------------------------------------------------------------------------------------------
# QoS profiles, as rosbag2 serializes them (version 9: policy names as strings): rosbags' Qos
# and its version-9 serialization (rosbags.rosbag2.metadata.dump_qos_v9).
# ---------------------------------------------------------------------------------------------
# rosbags is imported where it is used: a bag reader (play) starts without its import time.
def _policies() -> Tuple[Tuple[str, Any], ...]:
    from rosbags.interfaces import QosDurability, QosHistory, QosLiveliness, QosReliability
    return (('history', QosHistory), ('reliability', QosReliability),
            ('durability', QosDurability), ('liveliness', QosLiveliness))


def _policy(enum: Any, value: int) -> Any:
    """rmw's enum value as rosbags' enum member (UNKNOWN for a value rmw does not define)."""
    try:
        return enum(int(value))
    except ValueError:
        return enum.UNKNOWN


def _qos_time(ns: int) -> Any:
    """A duration given in ns (rmw's infinite = 2**63-1 ns) as rosbags' QosTime (sec, nsec)."""
    from rosbags.interfaces import QosTime
    return QosTime(int(ns) // 1_000_000_000, int(ns) % 1_000_000_000)


def make_qos(history: int, depth: int, reliability: int, durability: int,
             deadline_ns: int = INFINITE_NS, lifespan_ns: int = INFINITE_NS,
             liveliness: int = 1, liveliness_lease_ns: int = INFINITE_NS,
             avoid_ros_namespace_conventions: bool = False) -> Dict[str, Any]:
    """One QoS profile as a dict in rosbag2's version-9 layout, from rmw enum values; durations in ns."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
    from rosbags.rosbag2.metadata import dump_qos_v9
    qos = Qos(_policy(QosHistory, history), int(depth), _policy(QosReliability, reliability),
              _policy(QosDurability, durability), _qos_time(deadline_ns), _qos_time(lifespan_ns),
              _policy(QosLiveliness, liveliness), _qos_time(liveliness_lease_ns),
              bool(avoid_ros_namespace_conventions))
    return dict(dump_qos_v9([qos])[0])


def dump_qos(profiles: List[Dict[str, Any]]) -> str:
    """The YAML string rosbag2 stores in the MCAP channel metadata ``offered_qos_profiles``."""
    if not profiles:
        return ''
    return dump_yaml(profiles)


def normalize_qos(profile: Dict[str, Any]) -> Dict[str, Any]:
    """A profile from any metadata version (int or string policies) in version-9 form."""
    out = dict(profile)
    for key, enum in _policies():
        value = out.get(key)
        if isinstance(value, int):
            out[key] = _policy(enum, value).name.lower()
    return out


def parse_qos(value: Any) -> List[Dict[str, Any]]:
    """QoS profiles from a metadata.yaml entry or channel metadata (YAML string or list)."""
    if isinstance(value, str):
        if not value.strip():
            return []
        value = yaml.safe_load(value)
    if not value:
        return []
    return [normalize_qos(p) for p in value]


# ---------------------------------------------------------------------------------------------
# Type names, message definitions and type hashes from the installed interface packages.
# ---------------------------------------------------------------------------------------------
def normalize_type(msgtype: str) -> str:
    """'pkg/Type' (old bags) -> 'pkg/msg/Type'; 'pkg/msg/Type' unchanged."""
    parts = msgtype.split('/')
    if len(parts) == 2:
        return f'{parts[0]}/msg/{parts[1]}'
    return msgtype


def _share_dirs(pkg: str) -> List[Path]:
    dirs = []
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            candidate = Path(prefix) / 'share' / pkg
            if candidate.is_dir():
                dirs.append(candidate)
    return dirs


def _interface_file(msgtype: str, ext: str) -> Optional[Path]:
    pkg, ns, name = normalize_type(msgtype).split('/')
    for share in _share_dirs(pkg):
        path = share / ns / f'{name}{ext}'
        if path.is_file():
            return path
    return None


def _denormalize(msgtype: str) -> str:
    """'pkg/msg/Type' -> 'pkg/Type' (how a .msg file and rosbag2's 'MSG:' lines name it)."""
    pkg, _ns, name = normalize_type(msgtype).split('/')
    return f'{pkg}/{name}'


def _msg_dependencies(text: str, msgtype: str) -> List[str]:
    """The message types a .msg text uses, as 'pkg/Type', sorted (parsed by rosbags' msg parser)."""
    from rosbags.interfaces import Nodetype
    from rosbags.typesys import TypesysError, get_types_from_msg
    try:
        types = get_types_from_msg(text, normalize_type(msgtype))
    except TypesysError as exc:
        raise MissingDefinitionError(f'{msgtype}: its .msg does not parse ({exc})') from None
    deps = set()
    for _consts, fields in types.values():
        for _field, desc in fields:
            node = desc[1][0] if desc[0] in (Nodetype.ARRAY, Nodetype.SEQUENCE) else desc
            if node[0] == Nodetype.NAME:
                deps.add(_denormalize(node[1]))
    return sorted(deps)


class MissingDefinitionError(LookupError):
    """No .msg file for a type in AMENT_PREFIX_PATH."""


def message_definition(msgtype: str) -> Tuple[str, str]:
    """(encoding, text) of a type's full definition as rosbag2 embeds it.

    The type's own .msg text, then for every dependency (depth first, sorted, each once)
    a line of 80 '=' and 'MSG: pkg/Type', then its text.  Raises MissingDefinitionError.
    The .msg files' text verbatim, comments (the units) and default values included, as rosbag2
    writes it; rosbags' Typestore.generate_msgdef would regenerate the text without them
    (test_bags_library.py shows both against a bag rosbag2 recorded).
    """
    seen = set()

    def text_of(type_name: str) -> str:
        path = _interface_file(type_name, '.msg')
        if path is None:
            raise MissingDefinitionError(type_name)
        text = path.read_text()
        for dep in _msg_dependencies(text, type_name):
            if dep not in seen:
                seen.add(dep)
                text += '\n' + '=' * 80 + '\nMSG: ' + dep + '\n' + text_of(dep)
        return text

    return 'ros2msg', text_of(msgtype)


def type_hash_of_definition(msgtype: str, definition: str) -> str:
    """'RIHS01_<hex>' of a type from its full ros2msg definition (rosbags' Typestore.hash_rihs01)."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(definition, normalize_type(msgtype)))
    return str(store.hash_rihs01(normalize_type(msgtype)))


def type_hash_from_share(msgtype: str) -> str:
    """'RIHS01_<hex>' of an installed interface (its .msg files in AMENT_PREFIX_PATH; '' if none)."""
    from rosbags.typesys import TypesysError
    try:
        return type_hash_of_definition(msgtype, message_definition(msgtype)[1])
    except (MissingDefinitionError, TypesysError, KeyError):
        return ''


# ---------------------------------------------------------------------------------------------
# metadata.yaml
# ---------------------------------------------------------------------------------------------
@dataclass
class TopicInfo:
    """One topic of a bag."""

    name: str
    msgtype: str
    qos: List[Dict[str, Any]] = field(default_factory=list)
    type_hash: str = ''
    serialization_format: str = 'cdr'
    message_count: int = 0
    schema_encoding: str = 'ros2msg'
    schema_text: str = ''


def build_metadata(files: List[Tuple[str, int, int, int]], topics: List[TopicInfo],
                   custom_data: Optional[Dict[str, str]] = None) -> Dict[str, Any]:
    """The ``rosbag2_bagfile_information`` content (version 9).

    ``files``: (relative path, start ns, duration ns, message count) per storage file.
    """
    if files:
        start = min(f[1] for f in files)
        end = max(f[1] + f[2] for f in files)
    else:
        start, end = 0, 0
    return {
        'version': METADATA_VERSION,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': max(0, end - start)},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': sum(f[3] for f in files),
        'topics_with_message_count': [
            {'topic_metadata': {
                'name': t.name, 'type': t.msgtype,
                'serialization_format': t.serialization_format,
                'offered_qos_profiles': t.qos,
                'type_description_hash': t.type_hash},
             'message_count': t.message_count}
            for t in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [f[0] for f in files],
        'files': [{'path': f[0], 'starting_time': {'nanoseconds_since_epoch': f[1]},
                   'duration': {'nanoseconds': f[2]}, 'message_count': f[3]} for f in files],
        'custom_data': dict(custom_data or {}),
        'ros_distro': ROS_DISTRO,
    }


def write_metadata_yaml(bag_dir: Path, info: Dict[str, Any]) -> Path:
    """Write ``metadata.yaml`` atomically (tmp file + rename); returns its path."""
    path = Path(bag_dir) / 'metadata.yaml'
    tmp = path.with_suffix('.yaml.tmp')
    text = dump_yaml({'rosbag2_bagfile_information': info}) + '\n'
    with open(tmp, 'w', encoding='utf-8') as handle:
        handle.write(text)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(tmp, path)
    return path


# ---------------------------------------------------------------------------------------------
# Writer
# ---------------------------------------------------------------------------------------------
class BagWriteError(OSError):
    """Writing the bag failed (unwritable path, disk full ...); the message says what to do."""


def _explain(exc: OSError, path: Path) -> str:
    import errno
    reason = {errno.ENOSPC: 'the disk is full', errno.EDQUOT: 'the disk quota is exceeded',
              errno.EFBIG: 'the file size limit was reached',
              errno.EACCES: 'permission denied', errno.EROFS: 'the file system is read-only',
              errno.EPERM: 'permission denied'}.get(exc.errno, exc.strerror or str(exc))
    return f'{path}: {reason} ({exc.__class__.__name__}: {exc})'


class BagWriter:
    """Writes one bag directory.  Not thread-safe: call from one thread.

    ``opener`` (tests only) replaces ``open(path, 'xb')`` to inject file-layer errors.
    """

    def __init__(self, bag_dir: Path, custom_data: Optional[Dict[str, str]] = None,
                 attachments: Iterable[Tuple[str, bytes]] = (), flush_period_s: float = 0.5,
                 fsync: bool = True, compression: str = 'zstd',
                 opener: Optional[Callable[[Path], BinaryIO]] = None) -> None:
        self.bag_dir = Path(bag_dir)
        self.mcap_name = f'{self.bag_dir.name}_0.mcap'
        self.mcap_path = self.bag_dir / self.mcap_name
        self.custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self.attachments = list(attachments)
        self.flush_period_s = float(flush_period_s)
        self.fsync = fsync
        self.compression = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                            'none': CompressionType.NONE}[compression]
        self.opener = opener
        self.topics: Dict[int, TopicInfo] = {}
        self._schemas: Dict[str, int] = {}
        self._file: Optional[BinaryIO] = None
        self._writer: Optional[Writer] = None
        self._last_flush = time.monotonic()
        self.start_ns: Optional[int] = None
        self.end_ns = 0
        self.message_count = 0
        self.flushed_count = 0
        self.failed: Optional[str] = None
        self._fsync_thread: Optional[threading.Thread] = None
        self._fsync_error: Optional[OSError] = None

    # -- opening ----------------------------------------------------------------------------
    def open(self) -> None:
        """Create the directory and the MCAP file; raises BagWriteError with the reason."""
        if self.bag_dir.exists():
            raise BagWriteError(f'{self.bag_dir} exists already; choose another name with -o')
        try:
            self.bag_dir.mkdir(parents=True)
            self._file = (self.opener(self.mcap_path) if self.opener
                          else open(self.mcap_path, 'xb'))
            self._writer = Writer(self._file, compression=self.compression)
            self._writer.start(profile='ros2', library=LIBRARY)
            self._writer.add_metadata(RUN_CONFIG_RECORD, dict(self.custom_data))
            now = time.time_ns()
            for name, data in self.attachments:
                self._writer.add_attachment(create_time=now, log_time=now, name=name,
                                            media_type=_media_type(name), data=data)
            self._file.flush()
        except OSError as exc:
            self.failed = _explain(exc, self.mcap_path)
            raise BagWriteError(self.failed) from exc

    # -- topics and messages ----------------------------------------------------------------
    def add_topic(self, info: TopicInfo) -> int:
        """Register a topic (schema + channel); returns its channel id."""
        assert self._writer is not None
        try:
            schema_id = self._schemas.get(info.msgtype)
            if schema_id is None:
                schema_id = self._writer.register_schema(
                    name=info.msgtype, encoding=info.schema_encoding,
                    data=info.schema_text.encode())
                self._schemas[info.msgtype] = schema_id
            channel_id = self._writer.register_channel(
                topic=info.name, message_encoding=info.serialization_format,
                schema_id=schema_id,
                metadata={'offered_qos_profiles': dump_qos(info.qos),
                          'topic_type_hash': info.type_hash})
        except OSError as exc:
            self._fail(exc)
        self.topics[channel_id] = info
        return channel_id

    def write(self, channel_id: int, log_time_ns: int, data: bytes,
              publish_time_ns: Optional[int] = None) -> None:
        """Append one serialized message; flushes when ``flush_period_s`` has passed."""
        if self.failed:
            raise BagWriteError(self.failed)
        assert self._writer is not None
        try:
            self._writer.add_message(channel_id=channel_id, log_time=log_time_ns, data=data,
                                     publish_time=(log_time_ns if publish_time_ns is None
                                                   else publish_time_ns))
        except OSError as exc:
            self._fail(exc)
        self.topics[channel_id].message_count += 1
        self.message_count += 1
        self.start_ns = log_time_ns if self.start_ns is None else min(self.start_ns, log_time_ns)
        self.end_ns = max(self.end_ns, log_time_ns)
        if time.monotonic() - self._last_flush >= self.flush_period_s:
            self.flush()

    def flush(self) -> None:
        """Close the open chunk and write it out; by default also fsync the file, in a
        background thread so a slow disk does not stall the caller (skipped while the
        previous fsync still runs; the next flush covers it)."""
        if self._writer is None or self.failed:
            return
        try:
            self._writer.flush()
            if self._fsync_error is not None:
                raise self._fsync_error
            if self.fsync and not (self._fsync_thread and self._fsync_thread.is_alive()):
                self._fsync_thread = threading.Thread(target=self._fsync_now, daemon=True)
                self._fsync_thread.start()
        except OSError as exc:
            self._fail(exc)
        self._last_flush = time.monotonic()
        self.flushed_count = self.message_count

    def _fsync_now(self) -> None:
        try:
            os.fsync(self._file.fileno())
        except (OSError, ValueError) as exc:
            self._fsync_error = exc if isinstance(exc, OSError) else OSError(str(exc))

    def _join_fsync(self) -> None:
        if self._fsync_thread is not None:
            self._fsync_thread.join()
            self._fsync_thread = None

    def _fail(self, exc: OSError) -> None:
        self.failed = _explain(exc, self.mcap_path)
        raise BagWriteError(self.failed) from exc

    # -- closing ----------------------------------------------------------------------------
    def metadata(self) -> Dict[str, Any]:
        """The bag's metadata as it stands (version 9)."""
        start = self.start_ns or 0
        files = [(self.mcap_name, start, max(0, self.end_ns - start), self.message_count)]
        return build_metadata(files, list(self.topics.values()), self.custom_data)

    def close(self) -> Path:
        """Finish the MCAP (summary, indexes) and write metadata.yaml; returns the bag dir."""
        if self._writer is None:
            return self.bag_dir
        try:
            self._join_fsync()
            info = self.metadata()
            self._writer.add_metadata('rosbag2', {
                'serialized_metadata': dump_yaml(info)})
            self._writer.finish()
            self._file.flush()
            if self.fsync:
                os.fsync(self._file.fileno())
            self._file.close()
            self._writer = None
            write_metadata_yaml(self.bag_dir, info)
        except OSError as exc:
            self._fail(exc)
        return self.bag_dir

    def abandon(self) -> None:
        """After a failure: close the file without a summary (recover it later)."""
        self._join_fsync()
        self._writer = None
        if self._file is not None:
            try:
                self._file.close()
            except OSError:
                pass
            self._file = None


def _media_type(name: str) -> str:
    lower = name.lower()
    if lower.endswith(('.yaml', '.yml')):
        return 'application/yaml'
    if lower.endswith('.json'):
        return 'application/json'
    if lower.endswith(('.txt', '.md', '.csv', '.diff', '.patch')):
        return 'text/plain'
    return 'application/octet-stream'


# ---------------------------------------------------------------------------------------------
# Reader
# ---------------------------------------------------------------------------------------------
@dataclass
class BagMessage:
    """One message of a bag: topic, log time (ns), serialized CDR bytes, publish time (ns)."""

    topic: str
    log_time: int
    data: bytes
    publish_time: int


class BagError(ValueError):
    """A bag that cannot be read as it is; the message names the problem and the fix."""


class BagDamagedError(BagError):
    """Damaged chunks or MCAP structure (``damage`` lists them)."""

    def __init__(self, message: str, damage: List[Any]) -> None:
        super().__init__(message)
        self.damage = damage


def load_metadata_yaml(path: Path) -> Dict[str, Any]:
    """``rosbag2_bagfile_information`` of a bag's metadata.yaml; BagError if it is not valid."""
    fix = (f'Fix: restore it from a copy, or delete it and run `ros2 run wdm_bags recover '
           f'{path.parent}` to rebuild it from the .mcap file.')
    try:
        loaded = yaml.safe_load(path.read_text(encoding='utf-8'))
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise BagError(f'{path} is not valid YAML ({exc.__class__.__name__}: '
                       f'{str(exc).splitlines()[0] if str(exc) else ""}).  {fix}') from None
    info = loaded.get('rosbag2_bagfile_information') if isinstance(loaded, dict) else None
    if not isinstance(info, dict):
        raise BagError(f'{path} has no rosbag2_bagfile_information mapping (not a rosbag2 '
                       f'metadata file).  {fix}')
    names = info.get('relative_file_paths', [])
    topics = info.get('topics_with_message_count', []) or []
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names) or \
            not isinstance(topics, list) or \
            not all(isinstance(t, dict) and isinstance(t.get('topic_metadata'), dict)
                    for t in topics):
        raise BagError(f'{path}: relative_file_paths or topics_with_message_count is '
                       f'malformed.  {fix}')
    return info


class BagReader:
    """Reads rosbag2 MCAP bags (metadata versions 4..9) and bare .mcap files.

    Every file is checked first (``integrity.scan_mcap``: MCAP structure, every chunk
    decompressed and its CRC compared).  Damage raises BagDamagedError naming file, byte
    offset and time range of each damaged part, unless ``skip_damaged``: then the intact
    chunks (and the intact records of a cut-off chunk) are read and ``damage`` lists what
    was skipped.  ``topics`` holds TopicInfo per topic name (types normalized to
    pkg/msg/Type), ``custom_data`` the metadata's custom_data merged with our run-config
    record.
    """

    def __init__(self, path: Path, skip_damaged: bool = False) -> None:
        from . import integrity
        path = Path(path)
        self.path = path
        self.metadata: Dict[str, Any] = {}
        if path.is_dir():
            meta_path = path / 'metadata.yaml'
            if meta_path.is_file():
                self.metadata = load_metadata_yaml(meta_path)
                names = self.metadata.get('relative_file_paths') or []
                self.files = [path / n for n in names]
                missing = [str(f) for f in self.files if not f.is_file()]
                if missing:
                    raise BagError(f'{path}: metadata.yaml lists {", ".join(missing)}, which '
                                   f'does not exist.  Fix: restore the file, or delete '
                                   f'metadata.yaml and run `ros2 run wdm_bags recover {path}`.')
            else:
                self.files = sorted(path.glob('*.mcap'))
            if not self.files:
                raise FileNotFoundError(f'{path}: no .mcap file (is this a bag directory?)')
            storage = self.metadata.get('storage_identifier', 'mcap')
            if storage != 'mcap':
                raise BagError(f'{path}: storage {storage!r} is not supported (only mcap)')
        elif path.is_file():
            self.files = [path]
        else:
            raise FileNotFoundError(f'{path}: no such bag')
        self.topics: Dict[str, TopicInfo] = {}
        custom = self.metadata.get('custom_data')
        self.custom_data: Dict[str, str] = dict(custom) if isinstance(custom, dict) else {}
        self.attachments: List[Tuple[str, bytes]] = []
        self.start_ns = 0
        self.end_ns = 0
        self.message_count = 0
        self.skip_damaged = skip_damaged
        self.scans = [integrity.scan_mcap(f, keep_records=False) for f in self.files]
        self.damage = [d for sc in self.scans for d in sc.damage]
        if self.damage and not skip_damaged:
            raise BagDamagedError(
                f'{path}: the bag is damaged; nothing was read:\n'
                f'{integrity.summary_of(self.damage)}\n'
                f'  Fix: `ros2 run wdm_bags recover {path}` salvages every intact chunk '
                f'into a new bag, or pass --skip-damaged to read only the intact data.',
                self.damage)
        try:
            if self.damage:
                self._scan_salvaged()
            else:
                self._scan()
        except (McapError, struct.error, ValueError, KeyError, TypeError) as exc:
            if isinstance(exc, BagError):
                raise
            raise BagError(f'{path}: the MCAP summary is unreadable ({exc.__class__.__name__}: '
                           f'{exc}).  Fix: `ros2 run wdm_bags recover {path}`.') from None

    def _meta_topics(self) -> Dict[str, Dict[str, Any]]:
        meta_topics = {}
        for entry in self.metadata.get('topics_with_message_count') or []:
            tm = entry.get('topic_metadata', {})
            meta_topics[tm.get('name')] = tm
        return meta_topics

    def _topic_from_channel(self, channel: Channel, schema: Optional[Schema],
                            tm: Dict[str, Any]) -> TopicInfo:
        msgtype = normalize_type(schema.name if schema else tm.get('type', ''))
        qos = channel.metadata.get('offered_qos_profiles', tm.get('offered_qos_profiles', ''))
        return TopicInfo(
            name=channel.topic, msgtype=msgtype, qos=parse_qos(qos),
            type_hash=channel.metadata.get(
                'topic_type_hash', tm.get('type_description_hash', '')) or '',
            serialization_format=channel.message_encoding,
            schema_encoding=schema.encoding if schema else '',
            schema_text=schema.data.decode() if schema else '')

    def _add_yaml_only_topics(self, meta_topics: Dict[str, Dict[str, Any]]) -> None:
        # Topics declared in metadata.yaml but without a channel (0 messages).
        for name, tm in meta_topics.items():
            if name not in self.topics:
                self.topics[name] = TopicInfo(
                    name=name, msgtype=normalize_type(tm.get('type', '')),
                    qos=parse_qos(tm.get('offered_qos_profiles', '')),
                    type_hash=tm.get('type_description_hash', '') or '')

    def _scan(self) -> None:
        meta_topics = self._meta_topics()
        starts, ends = [], []
        for file_path in self.files:
            with open(file_path, 'rb') as handle:
                reader = make_reader(handle)
                summary = reader.get_summary()
                if summary is None:
                    raise BagError(f'{file_path}: no summary section (the recording was not '
                                   f'closed); run `ros2 run wdm_bags recover {self.path}`')
                stats = summary.statistics
                counts = dict(stats.channel_message_counts) if stats else {}
                if stats and stats.message_count:
                    starts.append(stats.message_start_time)
                    ends.append(stats.message_end_time)
                    self.message_count += stats.message_count
                for cid, channel in summary.channels.items():
                    info = self.topics.get(channel.topic)
                    if info is None:
                        info = self._topic_from_channel(
                            channel, summary.schemas.get(channel.schema_id),
                            meta_topics.get(channel.topic, {}))
                        self.topics[channel.topic] = info
                    info.message_count += counts.get(cid, 0)
                for record in reader.iter_metadata():
                    if record.name == RUN_CONFIG_RECORD:
                        for key, value in record.metadata.items():
                            self.custom_data.setdefault(key, value)
                for att in reader.iter_attachments():
                    self.attachments.append((att.name, bytes(att.data)))
        self._add_yaml_only_topics(meta_topics)
        if starts:
            self.start_ns, self.end_ns = min(starts), max(ends)

    def _scan_salvaged(self) -> None:
        """Topics, counts and times of the intact data of damaged files (skip_damaged)."""
        from . import integrity
        meta_topics = self._meta_topics()
        self._salvage: List[Tuple[Path, Any, Dict[int, Channel]]] = []
        times: List[int] = []
        for file_path, sc in zip(self.files, self.scans):
            self._salvage.append((file_path, sc, dict(sc.channels)))
            for channel in sc.channels.values():
                if channel.topic not in self.topics:
                    self.topics[channel.topic] = self._topic_from_channel(
                        channel, sc.schemas.get(channel.schema_id),
                        meta_topics.get(channel.topic, {}))
            for chunk in sc.chunks:
                for rec in integrity.chunk_records(file_path, chunk, sc.channels):
                    if isinstance(rec, Message) and rec.channel_id in sc.channels:
                        self.topics[sc.channels[rec.channel_id].topic].message_count += 1
                        self.message_count += 1
                        times.append(rec.log_time)
            for rec in sc.top_records:
                if isinstance(rec, Metadata) and rec.name == RUN_CONFIG_RECORD:
                    for key, value in rec.metadata.items():
                        self.custom_data.setdefault(key, value)
                elif isinstance(rec, Attachment):
                    self.attachments.append((rec.name, bytes(rec.data)))
        self._add_yaml_only_topics(meta_topics)
        if times:
            self.start_ns, self.end_ns = min(times), max(times)

    def messages(self, topics: Optional[Iterable[str]] = None,
                 start_ns: Optional[int] = None) -> Iterator[BagMessage]:
        """Messages in log-time order (merged over the bag's files)."""
        wanted = set(topics) if topics is not None else None
        if self.damage:
            streams = [self._salvaged_messages(entry, wanted, start_ns)
                       for entry in self._salvage]
        else:
            streams = [self._file_messages(p, wanted, start_ns) for p in self.files]
        for _t, _n, item in heapq.merge(*streams, key=lambda x: (x[0], x[1])):
            yield item

    @staticmethod
    def _file_messages(file_path: Path, wanted, start_ns) -> Iterator[Tuple[int, int, BagMessage]]:
        with open(file_path, 'rb') as handle:
            reader = make_reader(handle)
            n = 0
            for _schema, channel, msg in reader.iter_messages(
                    topics=list(wanted) if wanted is not None else None,
                    start_time=start_ns, log_time_order=True):
                n += 1
                yield (msg.log_time, n, BagMessage(channel.topic, msg.log_time,
                                                   bytes(msg.data), msg.publish_time))

    @staticmethod
    def _salvaged_messages(entry, wanted, start_ns) -> Iterator[Tuple[int, int, BagMessage]]:
        """Log-time order over the salvaged chunks: chunks by start time, a heap holding
        only the messages that a later chunk could still precede."""
        from . import integrity
        file_path, sc, channels = entry
        heap: List[Tuple[int, int, BagMessage]] = []
        n = 0
        for chunk in sorted(sc.chunks, key=lambda c: c.start_ns):
            while heap and heap[0][0] < chunk.start_ns:
                yield heapq.heappop(heap)
            for rec in integrity.chunk_records(file_path, chunk, channels):
                if not isinstance(rec, Message) or rec.channel_id not in channels:
                    continue
                topic = channels[rec.channel_id].topic
                if (wanted is not None and topic not in wanted) or \
                        (start_ns is not None and rec.log_time < start_ns):
                    continue
                n += 1
                heapq.heappush(heap, (rec.log_time, n, BagMessage(
                    topic, rec.log_time, bytes(rec.data), rec.publish_time)))
        while heap:
            yield heapq.heappop(heap)


# ---------------------------------------------------------------------------------------------
# Recovery
# ---------------------------------------------------------------------------------------------
@dataclass
class RecoverResult:
    """What ``recover_bag`` found and wrote.

    ``per_topic``: messages kept per topic; ``lost``: messages lost per topic (None when
    the count is unknown: a chunk cut off before its index); ``damage``: what was skipped.
    """

    bag_dir: Path
    mcap_path: Path
    message_count: int
    per_topic: Dict[str, int]
    truncated: bool
    error: str = ''
    lost: Dict[str, Optional[int]] = field(default_factory=dict)
    damage: List[Any] = field(default_factory=list)
    chunks_kept: int = 0
    chunks_damaged: int = 0


def _source_counts(bag_dir: Path) -> Optional[Dict[str, int]]:
    """Per-topic counts of the source's metadata.yaml (a closed bag), None if unusable."""
    meta = Path(bag_dir) / 'metadata.yaml'
    if not meta.is_file():
        return None
    try:
        info = load_metadata_yaml(meta)
        return {str(t['topic_metadata']['name']): int(t.get('message_count', 0))
                for t in info.get('topics_with_message_count') or []}
    except (BagError, KeyError, TypeError, ValueError, OSError):
        return None


def recover_bag(bag_dir: Path, keep_original: bool = False,
                out_dir: Optional[Path] = None) -> RecoverResult:
    """Rebuild an indexed MCAP and metadata.yaml for a killed recorder or a damaged bag.

    Walks the bag's .mcap record by record (``integrity.scan_mcap``): every intact chunk
    before and after a damaged one is copied, and of a chunk that is cut off or does not
    decompress to its end, the records before the damage; a chunk whose CRC does not match
    is dropped whole (its damage cannot be located).  Each source chunk becomes one chunk
    of the new file (the recorder's chunking is kept).  The new file replaces the original
    (kept as ``*.mcap.orig`` with ``keep_original``); with ``out_dir`` the recovered bag
    goes to that new directory and the original stays untouched.  Raises
    FileNotFoundError / OSError.
    """
    from . import integrity
    bag_dir = Path(bag_dir)
    candidates = sorted(p for p in bag_dir.glob('*.mcap'))
    if not candidates:
        raise FileNotFoundError(f'{bag_dir}: no .mcap file to recover')
    src = candidates[0]
    yaml_counts = _source_counts(bag_dir)
    scan = integrity.scan_mcap(src, keep_records=False)
    if out_dir is not None:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=False)
        dst = out_dir / f'{out_dir.name}_0.mcap'
    else:
        dst = src
    tmp = dst.with_suffix('.mcap.recovering')
    schema_map: Dict[int, int] = {}
    channel_map: Dict[int, int] = {}
    topics: Dict[int, TopicInfo] = {}
    custom: Dict[str, str] = {}
    start: Optional[int] = None
    end, count, chunks_kept = 0, 0, 0
    lost_idx: Dict[int, int] = {}
    unknown_loss = False
    with open(tmp, 'wb') as handle:
        writer = Writer(handle, compression=CompressionType.ZSTD, chunk_size=1 << 40)
        writer.start(profile='ros2', library=LIBRARY + ' (recovered)')

        def channel_of(cid: int) -> int:
            if cid not in channel_map:
                ch = scan.channels[cid]
                schema = scan.schemas.get(ch.schema_id)
                if schema is not None and schema.id not in schema_map:
                    schema_map[schema.id] = writer.register_schema(
                        schema.name, schema.encoding, bytes(schema.data))
                channel_map[cid] = writer.register_channel(
                    ch.topic, ch.message_encoding,
                    schema_map.get(ch.schema_id, 0), dict(ch.metadata))
                topics[cid] = TopicInfo(
                    name=ch.topic, msgtype=normalize_type(schema.name) if schema else '',
                    qos=parse_qos(ch.metadata.get('offered_qos_profiles', '')),
                    type_hash=ch.metadata.get('topic_type_hash', ''),
                    serialization_format=ch.message_encoding)
            return channel_map[cid]

        for rec in scan.top_records:
            if isinstance(rec, Metadata) and rec.name == RUN_CONFIG_RECORD:
                custom.update(rec.metadata)
                writer.add_metadata(rec.name, dict(rec.metadata))
            elif isinstance(rec, Attachment):
                writer.add_attachment(rec.create_time, rec.log_time, rec.name, rec.media_type,
                                      bytes(rec.data))
        for chunk in scan.chunks:
            kept_here: Dict[int, int] = {}
            for rec in integrity.chunk_records(src, chunk, scan.channels):
                if not isinstance(rec, Message) or rec.channel_id not in scan.channels:
                    continue
                writer.add_message(channel_of(rec.channel_id), rec.log_time, bytes(rec.data),
                                   rec.publish_time, rec.sequence)
                topics[rec.channel_id].message_count += 1
                kept_here[rec.channel_id] = kept_here.get(rec.channel_id, 0) + 1
                count += 1
                start = rec.log_time if start is None else min(start, rec.log_time)
                end = max(end, rec.log_time)
            if kept_here:
                chunks_kept += 1
            if not chunk.ok:
                if chunk.index_counts:
                    for cid, n in chunk.index_counts.items():
                        lost_idx[cid] = lost_idx.get(cid, 0) + max(0, n - kept_here.get(cid, 0))
                else:
                    unknown_loss = True
            writer.flush()   # one source chunk -> one chunk
        for cid in scan.channels:   # topics with no message left still appear (0 messages)
            channel_of(cid)
        first = start or 0
        files = [(dst.name, first, max(0, end - first), count)]
        info = build_metadata(files, list(topics.values()), custom)
        writer.add_metadata('rosbag2', {'serialized_metadata': dump_yaml(info)})
        writer.finish()
        handle.flush()
        os.fsync(handle.fileno())
    if keep_original and out_dir is None:
        os.replace(src, src.with_suffix('.mcap.orig'))
    os.replace(tmp, dst)
    write_metadata_yaml(dst.parent, info)
    per_topic = {t.name: t.message_count for t in topics.values()}
    lost: Dict[str, Optional[int]] = {}
    for cid, t in topics.items():
        if yaml_counts is not None and t.name in yaml_counts:
            lost[t.name] = max(0, yaml_counts[t.name] - t.message_count)
        elif unknown_loss:
            lost[t.name] = None
        else:
            lost[t.name] = lost_idx.get(cid, 0)
    damage = [d for d in scan.damage if d.kind != 'unfinished']
    truncated = any(d.kind in ('truncated', 'unfinished') for d in scan.damage) or \
        any(d.kind == 'chunk' and 'ends inside' in d.reason for d in scan.damage)
    error = '; '.join(d.describe() for d in scan.damage)
    return RecoverResult(dst.parent, dst, count, per_topic, truncated, error, lost, damage,
                         chunks_kept, sum(1 for c in scan.chunks if not c.ok))
