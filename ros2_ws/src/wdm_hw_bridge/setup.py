from glob import glob

from setuptools import find_packages, setup

package_name = 'wdm_hw_bridge'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/scripts', glob('scripts/*.sh')),
    ],
    install_requires=['setuptools', 'pyserial'],
    zip_safe=True,
    maintainer='WDM team',
    maintainer_email='wdm-team@example.com',
    description='WDM hardware bridge (encoder + servo) with safety logic and device emulator',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'hw_bridge = wdm_hw_bridge.node:main',
            'hw_bridge_ctl = wdm_hw_bridge.ctl:main',
            'emulator = wdm_hw_bridge.emulator.cli:main',
            'hw_bridge_guard = wdm_hw_bridge.guard:main',
            'run_emulated = wdm_hw_bridge.run_emulated:main',
        ],
    },
)
