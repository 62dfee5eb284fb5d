# Shared by the scripts that train (sourced): the loss options of the shipped recipe.
#
# The Lagrangian weights ramp up over the first half of training (--beta-warmup): the
# Lagrangian of an untrained network is orders of magnitude above its MSE. lagrangian-mse
# uses a beta_L far below the SPEC's 0.1: at 0.1 the Lagrangian term outweighs the MSE a
# hundredfold and the warm starts get worse than the cold start's (docs/history/results.md has
# the sweep). The term is in raw cost units (given here: toast-predictor train's default
# unit of lagrangian-mse is now the spread of L*), so the weight depends on the problem:
# PDG's costs are 1e5 times the rover's. lagrangian and lagrangian-grad keep the SPEC
# weights.
# loss_flags PROBLEM LOSS EPOCHS: the options of that loss.
loss_flags() {
  local beta=1e-4
  [ "$1" = pdg ] && beta=1e-11
  case "$2" in
    lagrangian-mse) echo "--lagrangian-unit raw --beta-l $beta --beta-warmup $(($3 / 2))" ;;
    lagrangian | lagrangian-grad) echo "--beta-warmup $(($3 / 2))" ;;
    *) echo "" ;;
  esac
}
