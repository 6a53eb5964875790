"""The members of a dispatch team (001 / 003 fetch/build, 004 pilot): ``member.DispatchMember`` follows dispatch
with a body that is the world's (``agents.body.SkillClient``) or nominal; the labs' members (``agents.fetchbuild``,
``agents.pilot``) give their durations and their scenario's rules."""
