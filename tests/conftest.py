"""Fixtures shared by the test modules."""

import pytest
import torch


@pytest.fixture(scope="module")
def single_thread():
    """Pin torch to one intra-op thread for a module (opt in with ``usefixtures``).

    The tensors of the model tests are tiny: intra-op threads cost more than they give, a lot on
    a busy machine.
    """
    n_threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n_threads)
