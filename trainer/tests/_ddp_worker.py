"""One process of the data-parallel test (run by torchrun from test_ddp.py).

Arguments: DATASET RUN_DIR OUT_DIR. Trains the tiny configuration through `Trainer.run` (which
evaluates and checkpoints on rank 0 only), saves this replica's weights and optimiser states,
then takes one more step and saves its losses: the ranks see different data, so their losses
differ while their weights must not.
"""

import copy
import sys
from pathlib import Path

import torch
import torch.distributed as dist

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _training_data import tiny_config  # noqa: E402

from gesticulate_trainer.train import Trainer, distributed_from_env  # noqa: E402


def main() -> None:
    dataset, run, out = map(Path, sys.argv[1:4])
    info = distributed_from_env()
    dist.init_process_group("gloo")
    config = tiny_config(dataset, "train.steps=6", "train.eval_every=3", "train.checkpoint_every=3")
    trainer = Trainer(config, run, info, progress=False)
    initial = {k: v.clone() for k, v in trainer.generator.state_dict().items()}
    trainer.run()
    # Deep copies: state dicts alias the live parameters, which the extra step changes.
    state = copy.deepcopy(
        {
            "initial": initial,
            "generator": trainer.generator.state_dict(),
            "critic": trainer.critic.state_dict(),
            "opt_generator": trainer.opt_g.state_dict(),
            "opt_critic": trainer.opt_c.state_dict(),
        }
    )
    state["losses"] = trainer.train_step()
    state["generator_after"] = trainer.generator.state_dict()
    torch.save(state, out / f"rank{info.rank}.pt")
    dist.destroy_process_group()


if __name__ == "__main__":
    main()
