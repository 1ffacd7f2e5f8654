from glob import glob

from setuptools import find_packages, setup

package_name = 'wdm_experiments'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='WDM rig team',
    maintainer_email='wdm-rig@example.com',
    description='The WDM rig experiments: configurations, batch runner CLI, excitation node, '
                'model fitting and the experiment runner.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'wdm_batch = wdm_experiments.batch_cli:main',
            'experiment = wdm_experiments.runner:main',
            'excitation = wdm_experiments.excitation_node:main',
            'validate_model = wdm_experiments.validate_model:main',
        ],
    },
)
