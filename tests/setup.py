# A test-only package: nothing is installed but its manifest, so colcon finds and tests it.
from setuptools import setup

package_name = 'trident_tests'

setup(
    name=package_name,
    version='0.1.0',
    packages=[],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Trident maintainers',
    maintainer_email='trident@example.com',
    description='The end-to-end tests of the Trident stack, for colcon test.',
    license='Apache-2.0',
    tests_require=['pytest'],
)
