"""Package setup of furuta_controller (ament_python)."""
from glob import glob

from setuptools import find_packages, setup

package_name = 'furuta_controller'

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
    description='LQ stabiliser, energy swing-up, filters, high-gain observer,...',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'controller = furuta_controller.controller_node:main',
            'observer = furuta_controller.observer_node:main',
            'lq_report = furuta_controller.report:main',
        ],
    },
)
