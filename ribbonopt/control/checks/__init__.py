"""What is checked of a design after it is tuned: certificates, delay and gain margins, the continuous loop, the held-out scenarios, the plant box, jitter."""
