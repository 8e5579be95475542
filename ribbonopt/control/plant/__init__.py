"""The plant the tuner designs against: the sampled bridge and force loop of each scenario, its variants, the scenario space and bank, the declared uncertainty."""
