"""ROS 2 launch file (full ROS install only; not tested here: the pip ROS has no `launch`):
the graph of `scripts/experiment.sh NAME --hardware emulated-serial|emulated-sysfs`: the emulated rig
(wdm_hw_bridge's emulator + hw_bridge, brought up by `hw_bridge_ctl up`), the recorders, the controller.

    ros2 launch wdm_experiments emulated_hardware.launch.py experiment:=delta_adaptive mode:=serial root:=/tmp/hw

Order as in wdm_hw_bridge.run_emulated: the bridge starts when the emulator has started, `hw_bridge_ctl
up` (configure, zero from the emulator's inclinometer, activate) when the bridge has, the controller
when `hw_bridge_ctl up` has exited.  The launch does not end by itself: stop it with Ctrl-C (the
controller and the bridge, which sends the servo to its safe position, get SIGINT).
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit, OnProcessStart
from launch_ros.actions import Node


def _graph(context):
    name = context.launch_configurations['experiment']
    mode = context.launch_configurations['mode']
    root = os.path.abspath(context.launch_configurations['root'])
    os.makedirs(root, exist_ok=True)
    hw_share = get_package_share_directory('wdm_hw_bridge')
    hw_params = os.path.join(hw_share, 'config', 'hw_bridge.yaml')
    exp = os.path.join(get_package_share_directory('wdm_experiments'), 'config', name + '.yaml')
    ctl = os.path.join(get_package_share_directory('wdm_controller'), 'config', 'adaptive_controller.yaml')
    import yaml
    block = ((yaml.safe_load(open(exp)) or {}).get('plant_sim') or {}).get('ros__parameters') or {}
    emulator = Node(package='wdm_hw_bridge', executable='emulator', output='log',
                    arguments=['--mode', mode, '--root', root, '--params-file', hw_params, '--plant', 'experiment',
                               '--test-model', str(block.get('test_model', 'none')),
                               '--theta0-deg', str(block.get('theta0_deg', 0.0))])
    device = ({'backend': 'serial', 'serial_port': os.path.join(root, 'ttyWDM0')} if mode == 'serial' else
              {'backend': 'sysfs', 'sysfs_root': root, 'max_pitch_rate_deg_s': 3000.0})
    bridge = Node(package='wdm_hw_bridge', executable='hw_bridge', output='screen',
                  parameters=[hw_params, device, {'encoder_stale_s': 0.5, 'link_timeout_s': 1.0,
                                                  'board_failsafe_timeout_s': 1.0}])
    up = Node(package='wdm_hw_bridge', executable='hw_bridge_ctl', output='screen',
              arguments=['up', '--inclinometer', os.path.join(root, 'inclinometer_deg'), '--retries', '10',
                         '--timeout', '20'])
    controller = Node(package='wdm_controller', executable='adaptive_controller', output='screen',
                      parameters=[ctl, exp, {'trigger': 'timer', 'use_sim_time': False}])
    record = Node(package='wdm_bags', executable='record', output='log',
                  arguments=['-o', os.path.join(root, 'bag'), '--all', '--experiment', name,
                             '--params-file', exp, '--params-file', ctl])
    return [record, emulator,
            RegisterEventHandler(OnProcessStart(target_action=emulator, on_start=[bridge])),
            RegisterEventHandler(OnProcessStart(target_action=bridge, on_start=[up])),
            RegisterEventHandler(OnProcessExit(target_action=up, on_exit=[controller]))]


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument('experiment', default_value='delta_adaptive'),
        DeclareLaunchArgument('mode', default_value='serial', description='serial or sysfs'),
        DeclareLaunchArgument('root', default_value='/tmp/wdm_emulated', description='device and run directory'),
        OpaqueFunction(function=_graph),
    ])
