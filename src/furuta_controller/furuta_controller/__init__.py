"""furuta_controller: LQ stabiliser, swing-up, filters, high-gain observer, references and metrics."""
