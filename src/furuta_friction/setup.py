"""Package setup of furuta_friction (ament_python)."""
from glob import glob

from setuptools import find_packages, setup

package_name = 'furuta_friction'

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
    description='Friction models and estimators of the thesis (Coulomb varian...',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'friction_estimator = furuta_friction.friction_estimator_node:main',
            'friction_report = furuta_friction.report:main',
        ],
    },
)
