"""What a result records of the machine that made it."""

import numpy as np
import torch

from swarm_isac.provenance import cpu_model, machine


def test_the_cpu_model_is_the_kernels_model_name(tmp_path):
    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\nvendor_id\t: AuthenticAMD\nmodel name\t: AMD EPYC 7B13\n")
    assert cpu_model(info) == "AMD EPYC 7B13"
    assert cpu_model(tmp_path / "missing")  # platform's answer where /proc has none


def test_machine_names_the_numeric_stack():
    made = machine()
    assert made["cpu"] and made["cpus"] >= 1
    assert made["packages"]["numpy"] == np.__version__
    assert made["packages"]["torch"] == torch.__version__
    assert made["torch_threads"] == torch.get_num_threads()
