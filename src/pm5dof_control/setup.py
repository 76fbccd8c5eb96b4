from setuptools import find_packages, setup

package_name = "pm5dof_control"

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
    description="The control laws of Guo et al. 2023 (joint PD, dynamic feedforward, computed torque with DNN "
                "feedback; eqs. 32-34), the controller's step and the controller node.",
    license="Apache-2.0",
    entry_points={
        # the paper's laws, registered as a user's are (pm5dof_graph.plugins)
        "pm5dof.laws": [
            "pd = pm5dof_control.paper_laws:JointPD",                       # eq. 32
            "feedforward = pm5dof_control.paper_laws:DynamicFeedforward",   # eq. 34
            "computed_torque = pm5dof_control.paper_laws:ComputedTorque",   # eq. 33
        ],
    },
)
