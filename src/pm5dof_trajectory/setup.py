from setuptools import find_packages, setup

package_name = "pm5dof_trajectory"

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
    description="The leading signals of Guo et al. 2023 and the trajectory node.",
    license="Apache-2.0",
    entry_points={
        # the signal kinds shipped, registered as a user's are (pm5dof_graph.plugins)
        "pm5dof.signals": [
            "sinusoid = pm5dof_trajectory.signals:SinusoidalSignal",   # the paper's leading signals
            "tool_path = pm5dof_trajectory.tool_path:ToolPathSignal",  # a path from a file (CSV or YAML)
            "part_program = pm5dof_trajectory.part_program:PartProgramSignal",  # G-code, its feed planned
            "hold = pm5dof_trajectory.hold:HoldSignal",  # hold a pose and take jobs
            "fourier = pm5dof_trajectory.fourier:FourierSignal",  # a Fourier series: identification's excitation
        ],
    },
)
