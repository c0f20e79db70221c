"""The reproduction of the paper: named configs, the resumable runner, the claim-by-claim report and plots."""
