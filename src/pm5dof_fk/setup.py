from setuptools import find_packages, setup

package_name = "pm5dof_fk"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["models/*.json"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="pm5dof maintainers",
    maintainer_email="maintainers@pm5dof.org",
    description="Forward-kinematics estimators of the 5-DoF mechanism: Newton's method and the DNN of section 5.1, "
                "and the FK node.",
    license="Apache-2.0",
    entry_points={
        # the paper's estimators, registered as a user's are (pm5dof_graph.plugins)
        "pm5dof.estimators": [
            "dnn = pm5dof_fk.estimators:DnnEstimator",          # section 5.1's network
            "newton = pm5dof_fk.estimators:NewtonEstimator",    # the paper's baseline
            "hybrid = pm5dof_fk.estimators:HybridEstimator",    # the network's answer refined by Newton
        ],
    },
)
