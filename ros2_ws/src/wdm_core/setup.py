from glob import glob

from setuptools import find_packages, setup

package_name = 'wdm_core'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['data/*.yaml']},
    include_package_data=True,
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/data', glob('wdm_core/data/*.yaml')),
    ],
    install_requires=['setuptools', 'numpy', 'scipy', 'PyYAML'],
    zip_safe=False,
    maintainer='WDM rig team',
    maintainer_email='wdm-rig@example.com',
    description='Pure-Python core of the WDM rig: the paper\'s plant model (Eq. (2)), servo, '
                'encoder, plant stepping, and the adaptive controller math (no rclpy).',
    license='Apache-2.0',
    tests_require=['pytest'],
)
