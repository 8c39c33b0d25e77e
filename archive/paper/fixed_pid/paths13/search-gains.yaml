overrides: []
budget_steps: 159351
search_episodes: 3
trials: 20
seed: 0
raise_to_episode: true
