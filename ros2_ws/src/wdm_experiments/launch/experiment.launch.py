"""ROS 2 launch file (full ROS install only; not tested here: the pip ROS has no `launch`):
the graph of `scripts/experiment.sh NAME` (wdm_experiments.runner) in lockstep or real time.

    ros2 launch wdm_experiments experiment.launch.py experiment:=delta_adaptive cycles:=8 out:=bags/run1
    ros2 launch wdm_experiments experiment.launch.py experiment:=delta_adaptive realtime:=true

Same nodes and parameters as the runner: wdm_bags record (bag in OUT/bag), adaptive_controller (or
the excitation node for open_loop_excitation), plant_sim.  In lockstep the start-up handshake
(ready_wait_for) orders the first messages, so the nodes start together; the launch ends when
plant_sim ends the run.  The runner also writes, from the bag, the CSV files, estimates.yaml and the
summary afterwards: `ros2 run wdm_bags export OUT` and `ros2 run wdm_bags summary OUT`.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch_ros.actions import Node

MANEUVER_PERIOD_S = 16.7


def _config(package, name):
    return os.path.join(get_package_share_directory(package), 'config', name + '.yaml')


def _graph(context):
    name = context.launch_configurations['experiment']
    cycles = float(context.launch_configurations['cycles'])
    realtime = context.launch_configurations['realtime'].lower() in ('1', 'true', 'yes')
    out = os.path.abspath(context.launch_configurations['out'] or os.path.join('bags', name))
    duration = round(cycles * MANEUVER_PERIOD_S, 6)
    exp, ctl, plant = _config('wdm_experiments', name), _config('wdm_controller', 'adaptive_controller'), \
        _config('wdm_plant_sim', 'plant_sim')
    driver = 'excitation' if name == 'open_loop_excitation' else 'adaptive_controller'
    plant_params = [plant, exp]
    ctl_params = [ctl, exp]
    if realtime:
        plant_params.append({'max_sim_time_s': duration + 5.0, 'lockstep': False})
        ctl_params.append({'trigger': 'timer', 'use_sim_time': False})
        exc_params = [exp, {'duration_s': duration, 'trigger': 'timer'}]
    else:
        plant_params.append({'max_sim_time_s': duration, 'ready_wait_for': driver + ',wdm_bag_recorder'})
        ctl_params.append({'ready_wait_for': 'plant_sim,wdm_bag_recorder'})
        exc_params = [exp, {'duration_s': duration, 'trigger': 'sample', 'use_sim_time': True,
                            'ready_wait_for': 'plant_sim,wdm_bag_recorder'}]
    record = Node(package='wdm_bags', executable='record', output='log',
                  arguments=['-o', os.path.join(out, 'bag'), '--all', '--experiment', name,
                             '--params-file', exp, '--params-file', ctl])
    if driver == 'excitation':
        drive = Node(package='wdm_experiments', executable='excitation', output='screen', parameters=exc_params)
    else:
        drive = Node(package='wdm_controller', executable='adaptive_controller', output='screen',
                     parameters=ctl_params)
    sim = Node(package='wdm_plant_sim', executable='plant_sim', output='screen', parameters=plant_params)
    end = RegisterEventHandler(OnProcessExit(target_action=sim, on_exit=[EmitEvent(event=Shutdown(
        reason='plant_sim ended the run'))]))
    return [record, drive, sim, end]


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument('experiment', default_value='delta_adaptive',
                              description='experiment name (a config/<name>.yaml of wdm_experiments)'),
        DeclareLaunchArgument('cycles', default_value='8', description='maneuver cycles (16.7 s each)'),
        DeclareLaunchArgument('realtime', default_value='false', description='real time instead of lockstep'),
        DeclareLaunchArgument('out', default_value='', description='run directory (default bags/<experiment>)'),
        OpaqueFunction(function=_graph),
    ])
