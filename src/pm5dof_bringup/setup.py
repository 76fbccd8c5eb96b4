from setuptools import find_packages, setup

package_name = "pm5dof_bringup"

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
    description="Starts, supervises and stops a pm5dof run",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "run = pm5dof_bringup.launch:main",
            "composed = pm5dof_bringup.composed:main",
            "node = pm5dof_bringup.composed:node",
            "pm5dof-param = pm5dof_bringup.param:main",
            "pm5dof-job = pm5dof_bringup.job:main",
        ],
    },
)
