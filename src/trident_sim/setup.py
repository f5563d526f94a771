from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'trident_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        (os.path.join('share', package_name, 'config'), glob('config/*')),
        (os.path.join('share', package_name, 'launch'), glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Trident maintainers',
    maintainer_email='trident@example.com',
    description=('Hybrid stance/flight model of Trident Climber, the simulation node '
                 'and the paper studies.'),
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'sim_node = trident_sim.sim_node:main',
            'sweep = trident_sim.studies.sweep:main',
            'optimize = trident_sim.studies.optimize:main',
            'jump = trident_sim.studies.jump:main',
            'uncertainty = trident_sim.studies.uncertainty:main',
            'calibrate = trident_sim.studies.calibrate:main',
            'reproduce = trident_sim.studies.reproduce:main',
        ],
    },
)
