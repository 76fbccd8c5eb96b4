from setuptools import find_packages, setup

package_name = "pm5dof_bag"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="pm5dof maintainers",
    maintainer_email="maintainers@pm5dof.org",
    description="Recording, reading and analysing pm5dof runs (rosbag2 layout, MCAP storage)",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "pm5dof-analyze = pm5dof_bag.analyze:main",
        ],
    },
)
