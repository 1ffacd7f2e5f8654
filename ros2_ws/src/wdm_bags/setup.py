from glob import glob

from setuptools import find_packages, setup

package_name = 'wdm_bags'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'bench']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='WDM rig team',
    maintainer_email='wdm-rig@example.com',
    description='rosbag2/MCAP recording, replay and offline analysis for the WDM rig.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'record = wdm_bags.record:main',
            'play = wdm_bags.play:main',
            'recover = wdm_bags.recover:main',
            'compare = wdm_bags.compare:main',
            'summary = wdm_bags.summary:main',
            'export = wdm_bags.export:main',
            'validate_model = wdm_bags.moved:validate_model',   # moved to wdm_experiments
            'whatif = wdm_bags.whatif:main',
            'excitation = wdm_bags.moved:excitation',   # moved to wdm_experiments
        ],
    },
)
