"""How a run was made: git revision, host, parameter files, free-form key=value.  Pure Python."""

import getpass
import os
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Dict, Iterable, List, Optional, Tuple


def repo_root() -> Path:
    """The repository root: $WDM_ROOT, else the git top level of this file, else the cwd."""
    env = os.environ.get('WDM_ROOT')
    if env:
        return Path(env)
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(['git', '-C', str(here), 'rev-parse', '--show-toplevel'],
                             capture_output=True, text=True, timeout=5, check=False)
        if out.returncode == 0:
            return Path(out.stdout.strip())
    except (OSError, subprocess.SubprocessError):
        pass
    return Path.cwd()


def git_revision(root: Optional[Path] = None) -> str:
    """'<sha>' or '<sha>-dirty' of the repository, '' if git is unavailable."""
    root = root or repo_root()
    try:
        sha = subprocess.run(['git', '-C', str(root), 'rev-parse', 'HEAD'],
                             capture_output=True, text=True, timeout=5, check=False)
        if sha.returncode != 0:
            return ''
        dirty = subprocess.run(['git', '-C', str(root), 'status', '--porcelain',
                                '--untracked-files=no'],
                               capture_output=True, text=True, timeout=10, check=False)
        return sha.stdout.strip() + ('-dirty' if dirty.stdout.strip() else '')
    except (OSError, subprocess.SubprocessError):
        return ''


def parse_meta(items: Iterable[str]) -> Dict[str, str]:
    """{'key': 'value'} from 'key=value' strings; raises ValueError naming a bad item."""
    out: Dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition('=')
        if not sep or not key.strip():
            raise ValueError(f"--meta {item!r}: expected key=value")
        out[key.strip()] = value
    return out


def run_config(meta: Dict[str, str], params_files: List[str], attach: List[str],
               experiment: str = '', test_model: str = '') -> Tuple[Dict[str, str],
                                                                  List[Tuple[str, bytes]]]:
    """(custom_data, attachments) describing this run; reads the files (OSError if missing)."""
    custom = {
        'wdm.git_revision': git_revision(),
        'wdm.recorded_by': 'wdm_bags record',
        'wdm.command_line': ' '.join(sys.argv),
        'wdm.host': socket.gethostname(),
        'wdm.user': _user(),
        'wdm.start_time_utc': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime()),
        'wdm.ros_domain_id': os.environ.get('ROS_DOMAIN_ID', '0'),
        'wdm.rmw_implementation': os.environ.get('RMW_IMPLEMENTATION', ''),
    }
    if experiment:
        custom['wdm.experiment'] = experiment
    if test_model:
        custom['wdm.test_model'] = test_model
    if params_files:
        custom['wdm.params_files'] = ','.join(str(Path(p).resolve()) for p in params_files)
    custom.update(meta)
    attachments = []
    for path in list(params_files) + list(attach):
        data = Path(path).read_bytes()
        attachments.append((Path(path).name, data))
    return custom, attachments


def _user() -> str:
    try:
        return getpass.getuser()
    except (OSError, KeyError):
        return ''
