"""Package setup of furuta_ros_support (ament_python)."""
from setuptools import find_packages, setup

package_name = 'furuta_ros_support'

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
    maintainer='furuta_ws maintainers',
    maintainer_email='furuta-ws@example.org',
    description='The ROS plumbing the furuta_ws nodes share: CDR layouts, scheduling, node helpers',
    license='Apache-2.0',
)
