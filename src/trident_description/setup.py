from glob import glob
import os

from setuptools import setup

package_name = 'trident_description'

setup(
    name=package_name,
    version='0.1.0',
    packages=[],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        (os.path.join('share', package_name, 'config'), glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Trident maintainers',
    maintainer_email='trident@example.com',
    description=("Trident Climber's robot file and the wall it climbs."),
    license='Apache-2.0',
)
