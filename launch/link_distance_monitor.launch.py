"""Start link_distance_monitor (and optionally robot_state_publisher) for a robot.

    ros2 launch link_distance_monitor link_distance_monitor.launch.py
    ros2 launch link_distance_monitor link_distance_monitor.launch.py \
        urdf_file:=/path/robot.urdf config_file:=/path/pairs.yaml namespace:=robot1

Defaults run the packaged demo arm. Values given here override the params file, because
launch_ros passes the parameters list to the node in order (--params-file, then the dict).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import Command, LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue


def generate_launch_description():
    share = get_package_share_directory('link_distance_monitor')
    urdf_file = LaunchConfiguration('urdf_file')
    config_file = LaunchConfiguration('config_file')
    params_file = LaunchConfiguration('params_file')
    namespace = LaunchConfiguration('namespace')
    use_sim_time = LaunchConfiguration('use_sim_time')

    arguments = [
        DeclareLaunchArgument(
            'urdf_file',
            default_value=os.path.join(share, 'robots', 'demo', 'demo_arm.urdf'),
            description='URDF of the robot ("" = the urdf: of config_file, else the robot_description topic)'),
        DeclareLaunchArgument(
            'config_file',
            default_value=os.path.join(share, 'config', 'demo_pairs.yaml'),
            description='pairs YAML: which link pairs to monitor'),
        DeclareLaunchArgument(
            'params_file',
            default_value=os.path.join(share, 'config', 'node_params.yaml'),
            description='node parameters YAML (rates, markers, thresholds, QLDPA bounds)'),
        DeclareLaunchArgument(
            'namespace', default_value='',
            description='namespace of the node (and of robot_state_publisher)'),
        DeclareLaunchArgument(
            'use_sim_time', default_value='false',
            description='use /clock (simulation) time'),
        DeclareLaunchArgument(
            'start_robot_state_publisher', default_value='false',
            description='also start robot_state_publisher with urdf_file (publishes /tf '
                        'from /joint_states and robot_description)'),
    ]

    monitor = Node(
        package='link_distance_monitor',
        executable='link_distance_monitor_node',
        name='link_distance_monitor',
        namespace=namespace,
        parameters=[
            params_file,
            {
                # value_type=str: a path must stay a string even if it looks like a number.
                'urdf_file': ParameterValue(urdf_file, value_type=str),
                'config_file': ParameterValue(config_file, value_type=str),
                'use_sim_time': ParameterValue(use_sim_time, value_type=bool),
            },
        ],
        output='screen',
    )

    robot_state_publisher = Node(
        package='robot_state_publisher',
        executable='robot_state_publisher',
        namespace=namespace,
        parameters=[{
            # robot_state_publisher takes the URDF text, not a path.
            'robot_description': ParameterValue(Command(['cat ', urdf_file]), value_type=str),
            'use_sim_time': ParameterValue(use_sim_time, value_type=bool),
        }],
        condition=IfCondition(LaunchConfiguration('start_robot_state_publisher')),
        output='screen',
    )

    return LaunchDescription(arguments + [monitor, robot_state_publisher])
