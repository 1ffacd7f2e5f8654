from setuptools import find_packages, setup

package_name = 'wdm_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='WDM rig team',
    maintainer_email='wdm-rig@example.com',
    description='Shared rclpy helpers for the WDM rig nodes.',
    license='Apache-2.0',
)
