from setuptools import find_packages, setup

package_name = "pm5dof_fk_training"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "benchmarks"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml", "README.md"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="pm5dof maintainers",
    maintainer_email="maintainers@pm5dof.org",
    description="Training the pm5dof forward-kinematics network (torch), and the research around it",
    license="Apache-2.0",
    entry_points={"console_scripts": ["train_fk = pm5dof_fk_training.training:main"]},
)
