"""Package setup of furuta_plant_sim (ament_python)."""
from glob import glob

from setuptools import find_packages, setup

package_name = 'furuta_plant_sim'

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
    description='Furuta pendulum model (eqs. 2.24-2.31), parameters and the s...',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'plant_sim = furuta_plant_sim.plant_sim_node:main',
            'plant_report = furuta_plant_sim.report:main',
        ],
    },
)
