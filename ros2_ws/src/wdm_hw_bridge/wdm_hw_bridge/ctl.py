"""hw_bridge_ctl: drive the hw_bridge lifecycle node and its services from a shell (no ros2cli needed).

    hw_bridge_ctl up                    # configure (if unconfigured) and activate; exit 0 when active
    hw_bridge_ctl up --inclinometer FILE          # ... zeroing (set_zero) between configure and activate
    hw_bridge_ctl configure | activate | deactivate | cleanup | shutdown
    hw_bridge_ctl state                 # print the lifecycle state
    hw_bridge_ctl zero --reference-deg 7.0        # set_zero from an inclinometer reading (degrees)
    hw_bridge_ctl zero --inclinometer FILE        # ... read off a file (the emulator's virtual inclinometer)
    hw_bridge_ctl estop | reset

Uses the standard lifecycle services /<node>/get_state and /<node>/change_state.
Exit codes: 0 done, 1 refused or failed, 3 the node did not answer within --timeout.
"""

import argparse
import math
import sys
import time

import rclpy
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from std_srvs.srv import Trigger

from wdm_msgs.srv import SetZero

TRANSITIONS = {'configure': Transition.TRANSITION_CONFIGURE, 'activate': Transition.TRANSITION_ACTIVATE,
               'deactivate': Transition.TRANSITION_DEACTIVATE, 'cleanup': Transition.TRANSITION_CLEANUP}
SHUTDOWN = {'unconfigured': Transition.TRANSITION_UNCONFIGURED_SHUTDOWN,
            'inactive': Transition.TRANSITION_INACTIVE_SHUTDOWN, 'active': Transition.TRANSITION_ACTIVE_SHUTDOWN}


class NoAnswerError(RuntimeError):
    pass


class Ctl:
    def __init__(self, node_name: str, timeout: float) -> None:
        self.node = rclpy.create_node('hw_bridge_ctl')
        self.name = node_name.strip('/')
        self.timeout = timeout

    def call(self, srv_type, service: str, request):
        client = self.node.create_client(srv_type, f'/{self.name}/{service}')
        if not client.wait_for_service(timeout_sec=self.timeout):
            raise NoAnswerError(f'service /{self.name}/{service} not available after {self.timeout:g} s')
        future = client.call_async(request)
        rclpy.spin_until_future_complete(self.node, future, timeout_sec=self.timeout)
        if not future.done():
            raise NoAnswerError(f'/{self.name}/{service} did not answer within {self.timeout:g} s')
        return future.result()

    def state(self) -> str:
        return self.call(GetState, 'get_state', GetState.Request()).current_state.label

    def transition(self, transition_id: int) -> bool:
        req = ChangeState.Request()
        req.transition.id = transition_id
        return bool(self.call(ChangeState, 'change_state', req).success)

    def up(self, zero_args=None) -> bool:
        state = self.state()
        if state == 'unconfigured' and not self.transition(Transition.TRANSITION_CONFIGURE):
            print(f'{self.name}: configure failed (see the node log)', file=sys.stderr)
            return False
        if zero_args is not None and not self.zero(zero_args):
            return False
        if self.state() == 'inactive' and not self.transition(Transition.TRANSITION_ACTIVATE):
            print(f'{self.name}: activate failed', file=sys.stderr)
            return False
        return self.state() == 'active'


    def zero(self, args) -> bool:
        for attempt in range(args.retries + 1):
            if attempt:
                time.sleep(0.5)
            res = self.call(SetZero, 'set_zero', SetZero.Request(reference_angle=_reference(args)))
            print(f'{res.message} (zero_offset_counts {res.zero_offset_counts})')
            if res.success:
                return True
        return False


def _reference(args) -> float:
    if args.reference_deg is not None:
        return math.radians(args.reference_deg)
    if args.inclinometer:
        with open(args.inclinometer) as fh:
            return math.radians(float(fh.read().strip()))
    raise SystemExit('zero needs --reference-deg or --inclinometer')


def run(ctl: Ctl, args) -> int:
    cmd = args.command
    if cmd == 'state':
        print(ctl.state())
        return 0
    if cmd == 'up':
        zero = args if (args.reference_deg is not None or args.inclinometer) else None
        ok = ctl.up(zero)
        print(f'{ctl.name}: {ctl.state()}')
        return 0 if ok else 1
    if cmd in TRANSITIONS:
        ok = ctl.transition(TRANSITIONS[cmd])
    elif cmd == 'shutdown':
        ok = ctl.transition(SHUTDOWN.get(ctl.state(), Transition.TRANSITION_ACTIVE_SHUTDOWN))
    elif cmd in ('estop', 'reset'):
        res = ctl.call(Trigger, 'e_stop' if cmd == 'estop' else 'reset_estop', Trigger.Request())
        print(res.message)
        ok = res.success
    else:   # zero
        ok = ctl.zero(args)
    if cmd in TRANSITIONS or cmd == 'shutdown':
        state = ctl.state() if cmd != 'shutdown' else 'finalized'
        print(f'{ctl.name}: {cmd} {"done" if ok else "FAILED"}; state {state}')
    return 0 if ok else 1


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog='hw_bridge_ctl', description=__doc__.split('\n\n')[0])
    ap.add_argument('command', choices=['up', 'state', 'shutdown', 'estop', 'reset', 'zero', *TRANSITIONS])
    ap.add_argument('--node', default='hw_bridge')
    ap.add_argument('--timeout', type=float, default=10.0, help='s to wait for the node')
    ap.add_argument('--reference-deg', type=float)
    ap.add_argument('--inclinometer')
    ap.add_argument('--retries', type=int, default=0, help='set_zero: retry this many times, 0.5 s apart')
    args, ros_args = ap.parse_known_args(argv)
    rclpy.init(args=ros_args)
    ctl = Ctl(args.node, args.timeout)
    try:
        code = run(ctl, args)
    except NoAnswerError as exc:
        print(f'hw_bridge_ctl: {exc}', file=sys.stderr)
        code = 3
    finally:
        ctl.node.destroy_node()
        rclpy.shutdown()
    sys.exit(code)
