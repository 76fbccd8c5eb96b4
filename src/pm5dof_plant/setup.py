from setuptools import find_packages, setup

package_name = "pm5dof_plant"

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
    description="Model, plant integrator and plant node of the pm5dof workbench",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "build_model = pm5dof_plant.compiled:main",
        ],
        # the paper's plant, registered as a user's is (pm5dof_plant.physics, pm5dof_graph.plugins)
        "pm5dof.plants": [
            "lagrangian = pm5dof_plant.plant:Plant",
        ],
    },
)
