"""Package setup of furuta_hw_bridge (ament_python)."""
from glob import glob

from setuptools import find_packages, setup

package_name = 'furuta_hw_bridge'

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
    maintainer='furuta_ws maintainers',
    maintainer_email='furuta-ws@example.org',
    description='Bridge between the topic contract and a real Furuta pendulum...',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'hw_bridge = furuta_hw_bridge.hw_bridge_node:main',
            'device_emulator = furuta_hw_bridge.emulator:main',
            'frame_tool = furuta_hw_bridge.frame_tool:main',
            'firmware_sim = furuta_hw_bridge.firmware_plant:main',
        ],
    },
)
