from glob import glob

from setuptools import find_packages, setup

package_name = "pm5dof_graph"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("../../config/*.yaml")),
        ("share/" + package_name + "/config/scenarios", glob("../../config/scenarios/*.yaml")),
        ("share/" + package_name + "/config/foxglove", glob("../../config/foxglove/*.json")),
        ("share/" + package_name + "/config/signals", glob("../../config/signals/*.yaml")
         + glob("../../config/signals/*.csv")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="pm5dof maintainers",
    maintainer_email="maintainers@pm5dof.org",
    description="The pm5dof node graph's plumbing: topics, QoS, codec, base node, handshake, spin loop, "
                "parameters, supervisor",
    license="Apache-2.0",
    entry_points={"console_scripts": []},
)
