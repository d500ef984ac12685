namespace handey {}
