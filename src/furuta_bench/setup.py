"""Package setup of furuta_bench (ament_python)."""
from glob import glob

from setuptools import find_packages, setup

package_name = 'furuta_bench'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.yaml')),
        ('share/' + package_name + '/urdf', glob('urdf/*.urdf')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='furuta_ws maintainers',
    maintainer_email='furuta-ws@example.org',
    description='Test cycles, recording, replay and offline scoring of fricti...',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'furuta = furuta_bench.cli:main',
            'recorder = furuta_bench.bags.recorder_node:main',
            'player = furuta_bench.bags.player_node:main',
            'bench = furuta_bench.bench_node:main',
            'composed_graph = furuta_bench.composed_graph_node:main',
            'joint_states = furuta_bench.display.joint_state_node:main',
        ],
    },
)
