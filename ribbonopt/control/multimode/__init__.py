"""Several target modes at once: one channel per mode (modal filter row, own filter,
delay and gain, force distribution over the pairs), tuned jointly (docs/multimode.md)."""
