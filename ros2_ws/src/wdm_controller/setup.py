from glob import glob

from setuptools import find_packages, setup

package_name = 'wdm_controller'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='WDM rig team',
    maintainer_email='wdm-rig@example.com',
    description='WDM adaptive controller node (the paper\'s adaptive feedback linearization at 61 Hz).',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'adaptive_controller = wdm_controller.adaptive_controller:main',
        ],
    },
)
