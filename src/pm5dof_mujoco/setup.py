from setuptools import find_packages, setup

package_name = "pm5dof_mujoco"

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
    description="Independent validation of the pm5dof dynamic model with MuJoCo",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "validate = pm5dof_mujoco.validation:main",
            "mjcf = pm5dof_mujoco.mjcf:main",
        ],
        "pm5dof.plants": [
            "mujoco = pm5dof_mujoco.plant:MujocoPhysics",  # the mechanism in MuJoCo, in the loop
        ],
    },
)
