from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'trident_mocap'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        (os.path.join('share', package_name, 'config'), glob('config/*')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Trident maintainers',
    maintainer_email='trident@example.com',
    description=('Vicon head-marker ingestion, Nexus CSV import and per-jump climbing '
                 'metrics for Trident.'),
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'mocap_node = trident_mocap.mocap_node:main',
            'analyze = trident_mocap.analyze_cli:main',
            'calibrate_wall = trident_mocap.calibrate_wall_cli:main',
        ],
    },
)
