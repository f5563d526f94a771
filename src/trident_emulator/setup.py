import os
import pathlib
import subprocess
import sys

from setuptools import find_packages, setup

package_name = 'trident_emulator'
FIRMWARE = pathlib.Path(__file__).resolve().parents[2] / 'firmware' / 'trident_teensy'
LIB = FIRMWARE / 'build' / 'emulator' / 'libtrident_fw.so'

# The firmware core as a shared library (C ABI), built by its own Makefile at package build
# time: the emulator runs the very code the board runs. Quiet: colcon parses this script's
# stdout when it inspects the package.
_make = subprocess.run(['make', '-s', '-C', str(FIRMWARE), 'BUILD=build/emulator', 'lib',
                        'CXXFLAGS=-std=c++17 -O2 -Wall -Wextra -Werror -Wshadow'],
                       capture_output=True, text=True)
if _make.returncode != 0:
    sys.exit(f'building {LIB} failed:\n{_make.stdout}{_make.stderr}')

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        (os.path.join('share', package_name, 'lib'), [os.path.relpath(LIB)]),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Trident maintainers',
    maintainer_email='trident@example.com',
    description=('teensy_emulator: the Teensy firmware core (C++, loaded through its C ABI) on '
                 'a pseudo-terminal, driving the trident_sim plant, with fault injection and a '
                 'Vicon stand-in.'),
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'teensy_emulator = trident_emulator.emulator:main',
        ],
    },
)
