from glob import glob

from setuptools import find_packages, setup

package_name = 'wdm_foxglove'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/foxglove', glob('foxglove/*.json')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='WDM rig team',
    maintainer_email='wdm-rig@example.com',
    description='Foxglove WebSocket bridge for the WDM rig (raw CDR, ros2msg schemas) and a layout.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'foxglove_bridge = wdm_foxglove.bridge:main',
        ],
    },
)
