"""The fetch/build team's simulated members (001, 003): the participant, the confederate assistant and the PR2."""
