"""The one exception every decoder of the contract raises."""


class ContractError(ValueError):
    """A payload or key that does not follow the contract (malformed, wrong version, non-finite)."""
