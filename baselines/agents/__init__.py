"""The built-in agents, by the names the command line uses."""

from gcrl_bench.baselines.agents.br_mher import BRMHER
from gcrl_bench.baselines.agents.her import HER
from gcrl_bench.baselines.agents.is_mher import ISMHER
from gcrl_bench.baselines.agents.mher import MHER
from gcrl_bench.baselines.agents.mher_lambda import MHERLambda
from gcrl_bench.baselines.agents.mmher import MMHER
from gcrl_bench.baselines.agents.qr_mher import QRMHER
from gcrl_bench.baselines.agents.tmher_lambda import TMHERLambda
from gcrl_bench.baselines.agents.wgcsl import WGCSL

AGENTS = {
    agent.name: agent
    for agent in (HER, MHER, MHERLambda, MMHER, ISMHER, TMHERLambda, QRMHER, BRMHER, WGCSL)
}
