"""furuta_controller: LQ stabiliser, energy swing-up, filters, high-gain observer, references and the error measure of the thesis, and the controller and observer nodes."""
