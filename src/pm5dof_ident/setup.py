from setuptools import find_packages, setup

package_name = "pm5dof_ident"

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
    description="Dynamic identification of the mechanism from its recordings: regressor, base parameters, "
                "excitation, estimators",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "pm5dof-identify = pm5dof_ident.cli:main",
        ],
    },
)
